# Pipeline end to end on a tiny column (2 mm lattice, 1 mm grains, 2 mm windows):
#  1. it runs; every node has K^t <= K^d and G^t <= G^d (checked in the report table);
#  2. rerunning after deleting the impact results reuses the cached window stage (no window is
#     solved again) and gives bit-identical impact results;
#  3. a homogeneous microstructure (all quartz) gives K^d = K^t = K and G^d = G^t = G (to
#     round-off, relative ~1e-15) and, with the state-based model (which reads the G fields),
#     the d / t impacts give the homogeneous (naive Voigt = Reuss) wave speed.
# Args: EXE, OUT.
set(ENV{OMP_NUM_THREADS} 2)
file(REMOVE_RECURSE ${OUT}_a ${OUT}_h)
set(ARGS --set discretization/spacing=2e-3 --set geometry/column_size=0.02,0.01,0.01
         --set geometry/impactor_size=0.004,0.01,0.01 --set microstructure/voxels_per_grain=1
         --set window/sizes=2e-3 --set study/realizations=2 --set study/end_times=10e-6
         --set output/plots=false)
execute_process(COMMAND ${EXE} ${ARGS} --output ${OUT}_a RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "pipeline failed: ${err}")
endif()
file(READ ${OUT}_a/report.md md)
if(NOT md MATCHES "\\| 2mm \\| 2 \\| [^|]+\\| [^|]+\\| [^|]+\\| [^|]+\\| yes \\|")
  message(FATAL_ERROR "K^t <= K^d, G^t <= G^d not reported at every node:\n${md}")
endif()
# the default microstructure carries the compliant phase (5th fraction)
if(NOT md MATCHES "plus compliant voxels \\(fractions [0-9.]+ [0-9.]+ [0-9.]+ [0-9.]+ 0\\.2\\)")
  message(FATAL_ERROR "the default microstructure should hold compliant voxels (0.2):\n${md}")
endif()
file(READ ${OUT}_a/summary.json A)
file(REMOVE_RECURSE ${OUT}_a/realizations ${OUT}_a/naive)
execute_process(COMMAND ${EXE} ${ARGS} --output ${OUT}_a RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR err MATCHES "windows in")
  message(FATAL_ERROR "the cached window stage was not reused: ${err}")
endif()
file(READ ${OUT}_a/summary.json B)
# the same folder spelled another way (./x/../a) reuses every impact run: no path in signatures
get_filename_component(parent ${OUT}_a DIRECTORY)
get_filename_component(leaf ${OUT}_a NAME)
execute_process(COMMAND ${EXE} ${ARGS} --output ./${leaf}/../${leaf} WORKING_DIRECTORY ${parent}
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT err MATCHES "([0-9]+) runs, ([0-9]+) already done")
  message(FATAL_ERROR "rerun with the folder spelled ./${leaf}/../${leaf} failed: ${err}")
endif()
if(NOT CMAKE_MATCH_1 STREQUAL CMAKE_MATCH_2)
  message(FATAL_ERROR "the same folder spelled differently redid impact runs: ${err}")
endif()
string(JSON n LENGTH "${A}" cases)
math(EXPR last "${n} - 1")
foreach(c RANGE ${last})
  string(JSON ha GET "${A}" cases ${c} state_hashes)
  string(JSON hb GET "${B}" cases ${c} state_hashes)
  if(NOT ha STREQUAL hb)
    message(FATAL_ERROR "cache reuse changed case ${c}: ${ha} vs ${hb}")
  endif()
endforeach()

execute_process(COMMAND ${EXE} ${ARGS} --set microstructure/volume_fractions=1,0,0,0
                --set microstructure/compliant_fraction=0 --set solver/bond_model=lps
                --output ${OUT}_h RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "homogeneous pipeline failed: ${err}")
endif()
file(READ ${OUT}_h/report.md mh)
# K^d and K^t equal 37 GPa, G^d and G^t 44 GPa up to round-off: SD 0 or below 1e-10 GPa
set(ro "(0|[0-9.]+e-1[0-9])")
if(NOT mh MATCHES "\\| 2mm \\| 2 \\| 37 ± ${ro} \\| 37 ± ${ro} \\| 44 ± ${ro} \\| 44 ± ${ro} \\| yes \\|")
  message(FATAL_ERROR "homogeneous microstructure: K^d, K^t should be 37 GPa, G^d, G^t 44:\n${mh}")
endif()
file(READ ${OUT}_h/summary.json H)
string(JSON w0 GET "${H}" cases 0 wave_speed_mean_m_s)
string(JSON w1 GET "${H}" cases 1 wave_speed_mean_m_s)
string(JSON w2 GET "${H}" cases 2 wave_speed_mean_m_s)
string(JSON w3 GET "${H}" cases 3 wave_speed_mean_m_s)
if(NOT w0 EQUAL w2 OR NOT w1 EQUAL w2 OR NOT w3 EQUAL w2)
  message(FATAL_ERROR "homogeneous: K^d ${w0}, K^t ${w1}, Voigt ${w2}, Reuss ${w3} differ")
endif()
# ... so the ensemble - naive columns of the bound-field rows are exactly 0 (not blank)
if(NOT mh MATCHES "t − Reuss" OR NOT mh MATCHES "\\| 0 ± [^|]+\\| 0 ± [^|]+\\| yes \\|")
  message(FATAL_ERROR "homogeneous: t - Reuss and d - Voigt should read 0:\n${mh}")
endif()
if(NOT mh MATCHES "state-based peridynamics")
  message(FATAL_ERROR "homogeneous run: the report does not name the state-based model:\n${mh}")
endif()
message(STATUS "pipeline: bounds ordered, cache reused bit-identically, homogeneous exact: OK")
