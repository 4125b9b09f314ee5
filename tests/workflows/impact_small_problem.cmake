# The small impact problem of the workflow's restart and rank tests (1 mm, 12 us, checkpoints every
# 20 steps, two extra tracers), as `common`.
set(common --set discretization/spacing=1e-3 --set geometry/impactor_size=0.004,0.006,0.006
    --set geometry/column_size=0.016,0.006,0.006 --set solver/end_time=12e-6
    --set output/times=2e-6,12e-6 --set output/plots=false --set output/checkpoint_interval=20
    --set impact/speed=300 --set tracers/extra_points=0.008,0.003,0.0005|0.015,0.0005,0.003)
