# Runs random_fields on a small 2D and 3D lattice and checks the outputs exist and are complete
# (no temporary files left, summary.json parses with the expected keys).
file(REMOVE_RECURSE ${OUT})
foreach(case 2d 3d)
  if(case STREQUAL 2d)
    set(args --set lattice/nx=96 --set lattice/ny=96 --set ensemble/n_realizations=4
             --set correlation/correlation_length=0.004)
  else()
    set(args --set lattice/dim=3 --set lattice/nx=24 --set lattice/ny=24 --set lattice/nz=24
             --set correlation/correlation_length=0.003 --set correlation/alpha=1.5
             --set marginal/distribution=weibull --set marginal/weibull_shape=5
             --set marginal/weibull_scale_from_mean=true --set marginal/mean=2627)
  endif()
  execute_process(COMMAND ${EXE} ${args} --set output/plots=false --output ${OUT}/${case}
                  RESULT_VARIABLE rc ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "random_fields ${case} failed (${rc}): ${err}")
  endif()
  foreach(f summary.json report.md parameters.prm)
    if(NOT EXISTS ${OUT}/${case}/${f})
      message(FATAL_ERROR "missing ${case}/${f}")
    endif()
  endforeach()
  file(GLOB h5 ${OUT}/${case}/fields_*.h5)
  file(GLOB xdmf ${OUT}/${case}/fields_*.xdmf)
  file(GLOB tmp ${OUT}/${case}/*.tmp)
  if(NOT h5 OR NOT xdmf OR tmp)
    message(FATAL_ERROR "${case}: h5='${h5}' xdmf='${xdmf}' leftover tmp='${tmp}'")
  endif()
  file(READ ${OUT}/${case}/summary.json js)
  string(JSON ncases LENGTH ${js} cases)
  string(JSON lc GET ${js} cases 0 model_correlation_length_m)
  if(ncases LESS 1 OR lc LESS_EQUAL 0)
    message(FATAL_ERROR "${case}: bad summary.json")
  endif()
endforeach()
