# GoogleTest suite, one executable per library area; run with ctest.
include(GoogleTest)
set(PERISCALE_TEST_DATA ${CMAKE_CURRENT_SOURCE_DIR}/data)

add_executable(test_randomfields
  randomfields/test_correlation.cc
  randomfields/test_rng.cc
  randomfields/test_embedding.cc
  randomfields/test_marginal.cc
  randomfields/test_statistics.cc
  randomfields/test_io.cc)
target_link_libraries(test_randomfields PRIVATE periscale::randomfields periscale::options
                      GTest::gtest_main)
gtest_discover_tests(test_randomfields DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

# Workflow building blocks that need no workflow run (header-only CsvTable).
add_executable(test_workflow_common workflows/test_csv.cc)
target_include_directories(test_workflow_common PRIVATE ${PROJECT_SOURCE_DIR}/workflows/common/include)
target_link_libraries(test_workflow_common PRIVATE periscale::options GTest::gtest_main)
gtest_discover_tests(test_workflow_common DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 60)

# Workflow command-line conventions: end-to-end runs of the random_fields binary.
set(RF $<TARGET_FILE:random_fields>)
add_test(NAME workflow.random_fields.small_run
  COMMAND ${CMAKE_COMMAND} -DEXE=${RF} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/wf_small
          -P ${CMAKE_CURRENT_SOURCE_DIR}/workflows/check_random_fields_run.cmake)
add_test(NAME workflow.random_fields.help COMMAND ${RF} --help)
set_tests_properties(workflow.random_fields.help PROPERTIES
  PASS_REGULAR_EXPRESSION "eq. \\(4\\).*set correlation_length")
add_test(NAME workflow.random_fields.rejects_out_of_range_in_file
  COMMAND ${RF} ${PERISCALE_TEST_DATA}/bad_alpha.prm --output ${CMAKE_CURRENT_BINARY_DIR}/wf_bad1)
set_tests_properties(workflow.random_fields.rejects_out_of_range_in_file PROPERTIES
  PASS_REGULAR_EXPRESSION "'correlation/alpha'; allowed: a list of values in \\[0, 2\\] \\[set at [^]]*bad_alpha.prm:4\\]")
add_test(NAME workflow.random_fields.rejects_unknown_key
  COMMAND ${RF} ${PERISCALE_TEST_DATA}/unknown_key.prm --output ${CMAKE_CURRENT_BINARY_DIR}/wf_bad2)
set_tests_properties(workflow.random_fields.rejects_unknown_key PROPERTIES
  PASS_REGULAR_EXPRESSION "unknown_key.prm:3: unknown parameter 'correlation/correlation_lenght'; did you mean 'correlation/correlation_length'\\?")
add_test(NAME workflow.random_fields.rejects_semantic_error_with_origin
  COMMAND ${RF} ${PERISCALE_TEST_DATA}/zero_alpha.prm --output ${CMAKE_CURRENT_BINARY_DIR}/wf_bad3)
set_tests_properties(workflow.random_fields.rejects_semantic_error_with_origin PROPERTIES
  PASS_REGULAR_EXPRESSION "correlation/alpha.*\\(0, 2\\].*zero_alpha.prm:3")
add_test(NAME workflow.random_fields.rejects_bad_set
  COMMAND ${RF} --set marginal/sd=-1 --output ${CMAKE_CURRENT_BINARY_DIR}/wf_bad4)
set_tests_properties(workflow.random_fields.rejects_bad_set PROPERTIES
  PASS_REGULAR_EXPRESSION "marginal/sd.*\\[0, inf\\).*--set")
add_test(NAME workflow.random_fields.rejects_zero_size_grid
  COMMAND ${RF} --set lattice/nx=0 --output ${CMAKE_CURRENT_BINARY_DIR}/wf_bad5)
set_tests_properties(workflow.random_fields.rejects_zero_size_grid PROPERTIES
  PASS_REGULAR_EXPRESSION "lattice/nx")

# JSON parameter files with ordinary keys (deal.II wants mangled ones: translated by App), with
# mangled keys, a bad value reported with its file and line, an unknown key by its name; a
# directory given as the parameter file.
add_test(NAME workflow.json.ordinary_keys
  COMMAND ${RF} ${PERISCALE_TEST_DATA}/ordinary_keys.json --output ${CMAKE_CURRENT_BINARY_DIR}/wf_json1)
set_tests_properties(workflow.json.ordinary_keys PROPERTIES
  PASS_REGULAR_EXPRESSION "wrote .*report.md" FAIL_REGULAR_EXPRESSION "error")
add_test(NAME workflow.json.ordinary_keys_applied
  COMMAND ${CMAKE_COMMAND} -E cat ${CMAKE_CURRENT_BINARY_DIR}/wf_json1/parameters.prm)
set_tests_properties(workflow.json.ordinary_keys_applied PROPERTIES DEPENDS workflow.json.ordinary_keys
  PASS_REGULAR_EXPRESSION "n_realizations *= 3.*seed *= 7")
add_test(NAME workflow.json.mangled_keys
  COMMAND ${RF} ${PERISCALE_TEST_DATA}/mangled_keys.json --output ${CMAKE_CURRENT_BINARY_DIR}/wf_json2)
set_tests_properties(workflow.json.mangled_keys PROPERTIES PASS_REGULAR_EXPRESSION "wrote .*report.md")
add_test(NAME workflow.json.bad_value_names_file_and_line
  COMMAND ${RF} ${PERISCALE_TEST_DATA}/bad_sd.json --output ${CMAKE_CURRENT_BINARY_DIR}/wf_json3)
set_tests_properties(workflow.json.bad_value_names_file_and_line PROPERTIES
  PASS_REGULAR_EXPRESSION "marginal/sd.*bad_sd.json:4")
add_test(NAME workflow.json.unknown_key_by_name
  COMMAND ${RF} ${PERISCALE_TEST_DATA}/unknown_key.json --output ${CMAKE_CURRENT_BINARY_DIR}/wf_json4)
set_tests_properties(workflow.json.unknown_key_by_name PROPERTIES
  PASS_REGULAR_EXPRESSION "unknown_key.json:[0-9]+: unknown parameter 'ensemble/n_realisations'; did you mean 'ensemble/n_realizations'\\?")
add_test(NAME workflow.cli.version_help_print_parameters
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/workflows/check_cli.sh ${PROJECT_BINARY_DIR}/bin
          ${CMAKE_CURRENT_BINARY_DIR}/wf_cli)
set_tests_properties(workflow.cli.version_help_print_parameters PROPERTIES
  PASS_REGULAR_EXPRESSION "round trips: ok" FAIL_REGULAR_EXPRESSION "FAIL")
# The README's and the examples' mpirun lines say how to run as root (OpenMPI refuses it).
add_test(NAME docs.mpirun_as_root
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/workflows/check_docs_mpirun.py
          ${PROJECT_SOURCE_DIR})
# Rooms (issue 34): the peridynamics library calls MPI from its Domain and checkpoint writer only.
add_test(NAME rooms.mpi_calls_in_domain_only
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_mpi_rooms.sh ${PROJECT_SOURCE_DIR})
# Every parameter path a library error names is a declared entry (the error's origin is found).
add_test(NAME rooms.error_parameters_declared
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/workflows/check_error_parameters.py
          ${PROJECT_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
set_tests_properties(rooms.error_parameters_declared PROPERTIES
  PASS_REGULAR_EXPRESSION "declared: ok" FAIL_REGULAR_EXPRESSION "FAIL")
add_test(NAME package.find_package_consumer
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/workflows/check_install.sh ${PROJECT_BINARY_DIR}
          ${CMAKE_CURRENT_SOURCE_DIR}/consumer ${CMAKE_CURRENT_BINARY_DIR}/pkg_install)
set_tests_properties(package.find_package_consumer PROPERTIES
  PASS_REGULAR_EXPRESSION "consumer: .*momentum error.*data found: ok" FAIL_REGULAR_EXPRESSION "FAIL")
add_test(NAME workflow.paraview.every_xdmf
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/workflows/check_paraview.sh ${PROJECT_BINARY_DIR}/bin
          ${CMAKE_CURRENT_BINARY_DIR}/wf_paraview)
set_tests_properties(workflow.paraview.every_xdmf PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900
  PASS_REGULAR_EXPRESSION "paraview check: ok" FAIL_REGULAR_EXPRESSION "FAIL")
# Every figure of a small run of each workflow is made and passes the figure rules of
# scripts/periscale/figures.py (units on every axis, font sizes, perceptual colour maps, shared
# colour ranges, log scales, legends for categories, integer ticks, no overlapping text);
# progress lines with ETA. Its outputs are the fixture of python.outputs.
add_test(NAME workflow.figures.style_rules
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/workflows/check_figures.sh ${PROJECT_BINARY_DIR}/bin
          ${CMAKE_CURRENT_BINARY_DIR}/wf_figures ${CMAKE_CURRENT_SOURCE_DIR}/workflows/problems)
set_tests_properties(workflow.figures.style_rules PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900
  FIXTURES_SETUP wf_outputs
  PASS_REGULAR_EXPRESSION "every axis and colour bar labelled" FAIL_REGULAR_EXPRESSION "FAIL")
# The Python package (scripts/periscale): its figure rules each catch the fault they name, and
# its reader over every workflow's outputs (every dataset with units and description, every
# dataset and column in docs/outputs.md, arrays consistent with the tables written by C++).
set(PERISCALE_PYTHONPATH "PYTHONPATH=${PROJECT_BINARY_DIR}/share/periscale/scripts")
add_test(NAME python.figure_rules
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python/test_figure_rules.py)
set_tests_properties(python.figure_rules PROPERTIES ENVIRONMENT "${PERISCALE_PYTHONPATH}"
  PASS_REGULAR_EXPRESSION "OK")
add_test(NAME python.outputs
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python/test_outputs.py
          ${CMAKE_CURRENT_BINARY_DIR}/wf_figures ${PROJECT_SOURCE_DIR}/docs/outputs.md)
set_tests_properties(python.outputs PROPERTIES ENVIRONMENT "${PERISCALE_PYTHONPATH}"
  FIXTURES_REQUIRED wf_outputs PASS_REGULAR_EXPRESSION "OK")
# The C++ example runs to its end and leaves its two files (its physics: test_boundaries.cc).
add_test(NAME example.pushed_bar
  COMMAND bash -c "rm -rf pushed_bar && $<TARGET_FILE:example_pushed_bar> pushed_bar && test -s pushed_bar/load_time.csv && grep -q 'rho c v A' pushed_bar/report.md"
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
add_test(NAME workflow.examples.parse
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/workflows/check_examples.sh ${PROJECT_BINARY_DIR}/bin
          ${PROJECT_SOURCE_DIR}/examples
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(workflow.examples.parse PROPERTIES
  PASS_REGULAR_EXPRESSION "files read by their workflows: ok" FAIL_REGULAR_EXPRESSION "FAIL")
add_test(NAME workflow.rejects_directory_as_parameter_file
  COMMAND ${RF} ${PERISCALE_TEST_DATA} --output ${CMAKE_CURRENT_BINARY_DIR}/wf_dir)
set_tests_properties(workflow.rejects_directory_as_parameter_file PROPERTIES
  PASS_REGULAR_EXPRESSION "not a regular file")

add_executable(test_peridynamics peridynamics/test_peridynamics.cc peridynamics/test_heterogeneity.cc
               peridynamics/test_trust.cc peridynamics/test_kernel_vs_scalar.cc
               peridynamics/test_state_based.cc
               peridynamics/test_laws.cc peridynamics/test_lattice.cc
               peridynamics/test_boundaries.cc peridynamics/test_applied_loads.cc
               peridynamics/test_effective_model.cc)
target_link_libraries(test_peridynamics PRIVATE periscale::peridynamics periscale::options
                      periscale::hdf5 GTest::gtest_main)
gtest_discover_tests(test_peridynamics DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
# The same suite with the bond kernel forced to the other instruction sets (the default run
# above uses the CPU's best): every build must give the scalar reference's forces on each.
foreach(isa generic avx2)
  add_test(NAME peridynamics.kernel_isa_${isa}
    COMMAND $<TARGET_FILE:test_peridynamics> --gtest_filter=*KernelVsScalar*:*Impact*:*Threads*:*Checkpoint*:TimeStep.*:Joint.*:StateBased.*:-StateBased.ImpactWaveSpeedFollowsPWaveModulus:*Lammps*)
  set_tests_properties(peridynamics.kernel_isa_${isa} PROPERTIES TIMEOUT 900
    ENVIRONMENT "PERISCALE_KERNEL_ISA=${isa}")
endforeach()

# One impact run over 1, 2 and 3 ranks (domain decomposition) against the same run on one rank.
add_executable(test_decomposition peridynamics/test_decomposition.cc
               peridynamics/test_decomposition_boundaries.cc)
target_link_libraries(test_decomposition PRIVATE periscale::peridynamics periscale::options
                      GTest::gtest)
foreach(np 1 2 3)
  add_test(NAME peridynamics.decomposition_np${np}
    COMMAND ${MPIEXEC_EXECUTABLE} --oversubscribe -np ${np} $<TARGET_FILE:test_decomposition>)
  set_tests_properties(peridynamics.decomposition_np${np} PROPERTIES TIMEOUT 600
    ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1")
endforeach()

set(IMPACT $<TARGET_FILE:impact>)
add_test(NAME workflow.impact.sigkill_resume_bit_identical
  COMMAND ${CMAKE_COMMAND} -DEXE=${IMPACT} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/wf_impact
          -P ${CMAKE_CURRENT_SOURCE_DIR}/workflows/check_impact_restart.cmake)
set_tests_properties(workflow.impact.sigkill_resume_bit_identical PROPERTIES TIMEOUT 600)
add_test(NAME workflow.impact.ranks_bit_identical
  COMMAND ${CMAKE_COMMAND} -DEXE=${IMPACT} -DMPIEXEC=${MPIEXEC_EXECUTABLE}
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/wf_impact_ranks
          -P ${CMAKE_CURRENT_SOURCE_DIR}/workflows/check_impact_ranks.cmake)
set_tests_properties(workflow.impact.ranks_bit_identical PROPERTIES TIMEOUT 600
  ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1")
add_test(NAME workflow.impact.rejects_negative_density
  COMMAND ${IMPACT} --set column/density=-1 --output ${CMAKE_CURRENT_BINARY_DIR}/wf_ib1)
set_tests_properties(workflow.impact.rejects_negative_density PROPERTIES
  PASS_REGULAR_EXPRESSION "'column/density'; allowed: \\[0, 100000\\] \\[set at --set column/density=-1")
add_test(NAME workflow.impact.rejects_horizon_below_spacing
  COMMAND ${IMPACT} --set discretization/horizon_factor=0.5 --output ${CMAKE_CURRENT_BINARY_DIR}/wf_ib2)
set_tests_properties(workflow.impact.rejects_horizon_below_spacing PROPERTIES
  PASS_REGULAR_EXPRESSION "horizon_factor'; allowed: \\[1, 20\\]")
add_test(NAME workflow.impact.rejects_zero_critical_stretch
  COMMAND ${IMPACT} --set column/critical_stretch=0 --output ${CMAKE_CURRENT_BINARY_DIR}/wf_ib3)
set_tests_properties(workflow.impact.rejects_zero_critical_stretch PROPERTIES
  PASS_REGULAR_EXPRESSION "column/critical_stretch")
add_test(NAME workflow.impact.rejects_zero_compressive_yield_ratio
  COMMAND ${IMPACT} --set column/compressive_yield_ratio=0 --output ${CMAKE_CURRENT_BINARY_DIR}/wf_ib5)
set_tests_properties(workflow.impact.rejects_zero_compressive_yield_ratio PROPERTIES
  PASS_REGULAR_EXPRESSION "column/compressive_yield_ratio.*\\(0, 1000000\\].*--set")
# The asymmetric-yield kernel variant runs dynamically (contact on, microplastic default): the
# solver's own checks (finite state, speed bound, energy growth) pass and the value is recorded.
add_test(NAME workflow.impact.compressive_yield_ratio_runs
  COMMAND sh -c "rm -rf \"$1\" && \"$0\" --set column/compressive_yield_ratio=10 \
    --set solver/end_time=6e-6 --set discretization/spacing=1e-3 \
    --set geometry/impactor_size=0.004,0.006,0.006 --set geometry/column_size=0.016,0.006,0.006 \
    --set output/plots=false --set output/times=6e-6 --output \"$1\" >/dev/null && \
    grep -q 'set compressive_yield_ratio *= 10' \"$1/parameters.prm\""
    ${IMPACT} ${CMAKE_CURRENT_BINARY_DIR}/wf_yield_ratio)
add_test(NAME workflow.impact.rejects_zero_safety_factor
  COMMAND ${IMPACT} --set solver/safety_factor=0 --output ${CMAKE_CURRENT_BINARY_DIR}/wf_ib4)
set_tests_properties(workflow.impact.rejects_zero_safety_factor PROPERTIES
  PASS_REGULAR_EXPRESSION "solver/safety_factor.*\\(0, 1\\]")
# Issue 12 item 6: a resting lattice (1e-9 m/s) has no first-motion front; the report must say
# so instead of fitting round-off (it printed -2786 m/s). Checked in the written report.md.
add_test(NAME workflow.impact.no_wave_at_rest
  COMMAND sh -c "rm -rf \"$1\" && \"$0\" --set impact/speed=1e-9 --set solver/end_time=6e-6 \
    --set discretization/spacing=1e-3 --set geometry/impactor_size=0.004,0.006,0.006 \
    --set geometry/column_size=0.016,0.006,0.006 --set output/plots=false --set output/times=6e-6 \
    --output \"$1\" >/dev/null && grep 'wave speed from tracer' \"$1/report.md\""
    ${IMPACT} ${CMAKE_CURRENT_BINARY_DIR}/wf_no_wave)
set_tests_properties(workflow.impact.no_wave_at_rest PROPERTIES
  PASS_REGULAR_EXPRESSION "no wave detected.*no wave detected" FAIL_REGULAR_EXPRESSION "[0-9] (±|[+]-) ")

# Stochastic studies (Monte Carlo ensembles): resume after SIGKILL, 1 vs 2 MPI ranks, naive
# averaging of a homogeneous case, invalid inputs.
set(UH $<TARGET_FILE:uncorrelated_heterogeneity>)
add_test(NAME workflow.study.kill_resume_ranks_naive
  COMMAND ${CMAKE_COMMAND} -DEXE=${UH} -DMPIEXEC=${MPIEXEC_EXECUTABLE}
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/wf_study
          -P ${CMAKE_CURRENT_SOURCE_DIR}/workflows/check_study_ensemble.cmake)
set_tests_properties(workflow.study.kill_resume_ranks_naive PROPERTIES TIMEOUT 600)
# A study split into realization-range jobs (concurrently, one on 2 ranks) + a gather equals the
# one-job study; missing runs are named; a rebuild recomputes nothing (issue 13).
add_test(NAME workflow.study.split_jobs_and_gather
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/workflows/check_study_split.sh
          $<TARGET_FILE_DIR:uncorrelated_heterogeneity> ${CMAKE_CURRENT_BINARY_DIR}/wf_split
          ${MPIEXEC_EXECUTABLE})
set_tests_properties(workflow.study.split_jobs_and_gather PROPERTIES TIMEOUT 600)
add_test(NAME workflow.study.effective_model
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/workflows/check_effective_model.sh
          $<TARGET_FILE_DIR:uncorrelated_heterogeneity> ${CMAKE_CURRENT_BINARY_DIR}/wf_effective
          ${MPIEXEC_EXECUTABLE})
set_tests_properties(workflow.study.effective_model PROPERTIES TIMEOUT 600
  PASS_REGULAR_EXPRESSION "effective model checks: ok")
# The study workflows on a problem file: cases on a named body, speeds on a named loading;
# 1 vs 2 ranks and ranges + gather equal one job; the impact workflow's ensemble of the same
# field gives the same rows; every study runs on it; bad entries refused (issue 35).
add_test(NAME workflow.study.problem_file
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/workflows/check_study_problem.sh
          $<TARGET_FILE_DIR:uncorrelated_heterogeneity> ${CMAKE_CURRENT_BINARY_DIR}/wf_study_problem
          ${MPIEXEC_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/workflows/problems)
set_tests_properties(workflow.study.problem_file PROPERTIES TIMEOUT 600
  PASS_REGULAR_EXPRESSION "study on a problem file: OK")
add_test(NAME workflow.study.rejects_end_times_count
  COMMAND ${UH} --set study/end_times=1e-5 --output ${CMAKE_CURRENT_BINARY_DIR}/wf_sb1)
set_tests_properties(workflow.study.rejects_end_times_count PROPERTIES
  PASS_REGULAR_EXPRESSION "study/end_times.*one per entry of study/speeds.*--set")
add_test(NAME workflow.study.rejects_unknown_case
  COMMAND ${UH} --set study/cases=homogenous --output ${CMAKE_CURRENT_BINARY_DIR}/wf_sb2)
set_tests_properties(workflow.study.rejects_unknown_case PROPERTIES
  PASS_REGULAR_EXPRESSION "study/cases.*homogeneous\\|node_locations_perturbed")
add_test(NAME workflow.study.rejects_zero_weibull_shape
  COMMAND ${UH} --set heterogeneity/weibull_shapes=0 --output ${CMAKE_CURRENT_BINARY_DIR}/wf_sb3)
set_tests_properties(workflow.study.rejects_zero_weibull_shape PROPERTIES
  PASS_REGULAR_EXPRESSION "heterogeneity/weibull_shapes.*--set")
add_test(NAME workflow.study.density_help COMMAND $<TARGET_FILE:density_random_field> --help)
set_tests_properties(workflow.study.density_help PROPERTIES
  PASS_REGULAR_EXPRESSION "fluctuation_divisor.*correlation_length")
# Time-step study on a tiny lattice: runs, and reports the field differences between S values.
add_test(NAME workflow.study.timestep_small
  COMMAND $<TARGET_FILE:timestep_stability> --set discretization/spacing=2e-3
          --set study/end_times=10e-6,2e-6 --set timestep/safety_factors_low_speed=0.8,0.4
          --set timestep/safety_factors_high_speed=0.8,0.4 --set output/plots=false
          --output ${CMAKE_CURRENT_BINARY_DIR}/wf_ts)
set_tests_properties(workflow.study.timestep_small PROPERTIES
  PASS_REGULAR_EXPRESSION "wrote .*report.md")

# Fault injection (hardening): full disk under MPI, racing writers, damaged checkpoints, SIGKILL
# while results are written.
foreach(mode disk_full concurrent truncated_ckpt isa_resume kill_writes)
  add_test(NAME workflow.fault_injection.${mode}
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/workflows/fault_injection.sh ${mode}
            $<TARGET_FILE_DIR:impact> ${CMAKE_CURRENT_BINARY_DIR}/wf_fault_${mode} ${MPIEXEC_EXECUTABLE})
  set_tests_properties(workflow.fault_injection.${mode} PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
endforeach()

# Hardening, second pass: shell metacharacters in output paths, CLI and parameter-file edge
# cases, a study without a detected wave, an earlier run's files in a reused folder.
foreach(mode plot_paths cli no_wave stale_files)
  add_test(NAME workflow.hardening.${mode}
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/workflows/check_hardening.sh ${mode}
            $<TARGET_FILE_DIR:impact> ${CMAKE_CURRENT_BINARY_DIR}/wf_hardening_${mode})
  set_tests_properties(workflow.hardening.${mode} PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77)
endforeach()

add_test(NAME workflow.bounds_convergence.hdf5_windows_and_sizes
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/workflows/check_bounds_hdf5.sh
          $<TARGET_FILE_DIR:bounds_convergence> ${CMAKE_CURRENT_BINARY_DIR}/wf_bc_hdf5)
set_tests_properties(workflow.bounds_convergence.hdf5_windows_and_sizes PROPERTIES TIMEOUT 300)
# User-defined problems (the problem section): every feature, resume, 2 ranks, the paper's
# problem as a file, bad problem files, the examples against their references.
foreach(mode features paper errors ensemble examples)
  add_test(NAME workflow.problem.${mode}
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/workflows/check_problem_files.sh ${mode}
            $<TARGET_FILE_DIR:impact> ${CMAKE_CURRENT_BINARY_DIR}/wf_problem_${mode}
            ${PROJECT_SOURCE_DIR} ${MPIEXEC_EXECUTABLE})
  set_tests_properties(workflow.problem.${mode} PROPERTIES TIMEOUT 600)
endforeach()
# Bad values for every numeric/list parameter of every workflow (huge and duplicate values in CI; run the
# script without --kinds for the full table, about 11 min on 2 cores).
add_test(NAME workflow.fuzz_parameters
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/workflows/fuzz_parameters.py
          $<TARGET_FILE_DIR:impact> ${CMAKE_CURRENT_BINARY_DIR}/wf_fuzz --kinds huge,duplicate,special)
set_tests_properties(workflow.fuzz_parameters PROPERTIES TIMEOUT 1200)

add_executable(test_homogenization homogenization/test_homogenization.cc)
target_link_libraries(test_homogenization PRIVATE periscale::homogenization periscale::options
                      MPI::MPI_CXX GTest::gtest)
gtest_discover_tests(test_homogenization DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
add_executable(test_permeability homogenization/test_permeability.cc)
target_link_libraries(test_permeability PRIVATE periscale::homogenization periscale::options
                      MPI::MPI_CXX GTest::gtest)
gtest_discover_tests(test_permeability DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
add_executable(test_finite_strain homogenization/test_finite_strain.cc homogenization/test_hyperelastic.cc)
target_link_libraries(test_finite_strain PRIVATE periscale::homogenization periscale::options
                      MPI::MPI_CXX GTest::gtest)
gtest_discover_tests(test_finite_strain DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
# the distributed (p4est + Trilinos) window solve on 2 MPI ranks against the serial direct one
add_test(NAME homogenization.distributed_window_2_ranks
  COMMAND ${MPIEXEC_EXECUTABLE} --oversubscribe -np 2 $<TARGET_FILE:test_homogenization>
          --gtest_filter=Homogenization.DistributedWindowMatchesSerial)
set_tests_properties(homogenization.distributed_window_2_ranks PROPERTIES TIMEOUT 300
  ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1"
  PASS_REGULAR_EXPRESSION "PASSED.*1 test" FAIL_REGULAR_EXPRESSION "FAILED")

# permeability_bounds workflow (Fig. 4b): ordering per window, statistics, ranks/threads, a slit
add_test(NAME workflow.permeability_bounds.checks
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/workflows/check_permeability.sh
          $<TARGET_FILE_DIR:permeability_bounds> ${CMAKE_CURRENT_BINARY_DIR}/wf_perm
          ${MPIEXEC_EXECUTABLE})
set_tests_properties(workflow.permeability_bounds.checks PROPERTIES TIMEOUT 300
  PASS_REGULAR_EXPRESSION "permeability_bounds checks passed")
# finite_strain_bounds workflow (Fig. 4c): energy ordering, affine bound, statistics, ranks/threads
add_test(NAME workflow.finite_strain_bounds.checks
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/workflows/check_finite_strain.sh
          $<TARGET_FILE_DIR:finite_strain_bounds> ${CMAKE_CURRENT_BINARY_DIR}/wf_fs
          ${MPIEXEC_EXECUTABLE})
set_tests_properties(workflow.finite_strain_bounds.checks PROPERTIES TIMEOUT 300
  PASS_REGULAR_EXPRESSION "finite_strain_bounds checks passed")
# bounds_convergence workflow: a small run (scalar + elasticity, all BCs) and invalid inputs.
set(BCV $<TARGET_FILE:bounds_convergence>)
add_test(NAME workflow.bounds_convergence.small_run
  COMMAND ${BCV} --set study/deltas=1,2,4 --set study/realizations=3 --set output/plots=false
          --output ${CMAKE_CURRENT_BINARY_DIR}/wf_bc)
set_tests_properties(workflow.bounds_convergence.small_run PROPERTIES
  PASS_REGULAR_EXPRESSION "wrote .*report.md")
add_test(NAME workflow.bounds_convergence.statistics_and_phases
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/workflows/check_bounds_statistics.sh
          $<TARGET_FILE_DIR:bounds_convergence> ${CMAKE_CURRENT_BINARY_DIR}/wf_bc_stats
          ${MPIEXEC_EXECUTABLE})
set_tests_properties(workflow.bounds_convergence.statistics_and_phases PROPERTIES TIMEOUT 300
  PASS_REGULAR_EXPRESSION "statistics and N-phase windows: all as expected")
add_test(NAME workflow.bounds_convergence.rejects_negative_modulus
  COMMAND ${BCV} --set microstructure/phase0_bulk_modulus=-2 --output ${CMAKE_CURRENT_BINARY_DIR}/wf_bc1)
set_tests_properties(workflow.bounds_convergence.rejects_negative_modulus PROPERTIES
  PASS_REGULAR_EXPRESSION "invalid value '-2' for parameter 'microstructure/phase0_bulk_modulus'; allowed: \\[0, inf\\) \\[set at --set")
# zero passes the declared pattern [0, inf) and is refused by the run's own check, (0, inf)
add_test(NAME workflow.bounds_convergence.rejects_zero_modulus
  COMMAND ${BCV} --set microstructure/phase0_bulk_modulus=0 --output ${CMAKE_CURRENT_BINARY_DIR}/wf_bc1z)
set_tests_properties(workflow.bounds_convergence.rejects_zero_modulus PROPERTIES
  PASS_REGULAR_EXPRESSION "phase0_bulk_modulus.*\\(0, inf.*--set")
add_test(NAME workflow.bounds_convergence.rejects_missing_hdf5
  COMMAND ${BCV} --set microstructure/type=hdf5 --output ${CMAKE_CURRENT_BINARY_DIR}/wf_bc2)
set_tests_properties(workflow.bounds_convergence.rejects_missing_hdf5 PROPERTIES
  PASS_REGULAR_EXPRESSION "microstructure/hdf5_file")

# Pipeline (issue 6): end to end on a tiny column; invalid window sizes.
set(PL $<TARGET_FILE:pipeline>)
add_test(NAME workflow.pipeline.end_to_end
  COMMAND ${CMAKE_COMMAND} -DEXE=${PL} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/wf_pl
          -P ${CMAKE_CURRENT_SOURCE_DIR}/workflows/check_pipeline.cmake)
set_tests_properties(workflow.pipeline.end_to_end PROPERTIES TIMEOUT 600)
add_test(NAME workflow.pipeline.rejects_window_smaller_than_grain
  COMMAND ${PL} --set window/sizes=1e-3 --set microstructure/grain_size=2e-3
          --output ${CMAKE_CURRENT_BINARY_DIR}/wf_pl1)
set_tests_properties(workflow.pipeline.rejects_window_smaller_than_grain PROPERTIES
  PASS_REGULAR_EXPRESSION "window/sizes.*smaller than a grain.*--set")
add_test(NAME workflow.pipeline.rejects_window_not_fitting_lattice
  COMMAND ${PL} --set window/sizes=1.5e-3 --output ${CMAKE_CURRENT_BINARY_DIR}/wf_pl2)
set_tests_properties(workflow.pipeline.rejects_window_not_fitting_lattice PROPERTIES
  PASS_REGULAR_EXPRESSION "window/sizes.*whole number of lattice spacings")
# a bad study entry stops the run before the window stage computes anything (no fields/)
add_test(NAME workflow.pipeline.rejects_study_entry_before_windows
  COMMAND /bin/bash -c "rm -rf \"$1\"; \"$0\" --set study/cases=bogus --output \"$1\"; rc=$?; \
    [ $rc -eq 1 ] || { echo \"rc $rc\"; exit 1; }; [ ! -e \"$1/fields\" ] || { echo 'window stage ran'; exit 1; }"
          ${PL} ${CMAKE_CURRENT_BINARY_DIR}/wf_pl3)
set_tests_properties(workflow.pipeline.rejects_study_entry_before_windows PROPERTIES
  PASS_REGULAR_EXPRESSION "study/cases.*bound_Kd")

# Every case a user can select runs dynamically in every study workflow, for every bond model
# (the state-based lps included):
# 2 mm lattice; at 100 m/s dt ~ 2.3e-7 s (6 us: >= 20 steps), at 4000 m/s the contact travel
# bound gives dt ~ 9e-8 s (2 us: >= 20 steps). Perturbed lattices, joints and both Weibull
# properties included (the node-perturbation case used to crash at step 1 on AVX-512).
foreach(model elastic_brittle microelastic microplastic lps)
  foreach(wf uncorrelated_heterogeneity density_random_field timestep_stability)
    add_test(NAME workflow.study.every_case_runs.${wf}.${model}
      COMMAND $<TARGET_FILE:${wf}> --set discretization/spacing=2e-3 --set study/speeds=100,4000
              --set study/end_times=6e-6,2e-6 --set study/realizations=1 --set output/plots=false
              --set solver/bond_model=${model}
              --output ${CMAKE_CURRENT_BINARY_DIR}/wf_cases_${wf}_${model})
    set_tests_properties(workflow.study.every_case_runs.${wf}.${model} PROPERTIES TIMEOUT 600
      PASS_REGULAR_EXPRESSION "wrote .*report.md" FAIL_REGULAR_EXPRESSION "error:")
  endforeach()
endforeach()
# The coarse-spacing case that stopped with NaN at step 1 (impactor lattice overlapping the
# column by half a cell; a node landed exactly on another).
add_test(NAME workflow.study.coarse_2mm_4000_1us
  COMMAND ${UH} --set discretization/spacing=2e-3 --set study/speeds=4000 --set study/end_times=1e-6
          --set output/plots=false --output ${CMAKE_CURRENT_BINARY_DIR}/wf_coarse)
set_tests_properties(workflow.study.coarse_2mm_4000_1us PROPERTIES TIMEOUT 600
  PASS_REGULAR_EXPRESSION "wrote .*report.md" FAIL_REGULAR_EXPRESSION "error:")
# One driver: the impact workflow and a study's homogeneous case (both run_impact) end in the
# same state for the same problem.
add_test(NAME workflow.impact.same_state_hash_as_study_driver
  COMMAND ${CMAKE_COMMAND} -DIMPACT=${IMPACT} -DSTUDY=${UH} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/wf_hash
          -P ${CMAKE_CURRENT_SOURCE_DIR}/workflows/check_one_driver.cmake)
set_tests_properties(workflow.impact.same_state_hash_as_study_driver PROPERTIES TIMEOUT 600)
