# The impact workflow and the study driver share run_impact: the same problem must end in the
# same state (state_hash), and the impact run must end exactly at end_time (no overshoot).
set(common --set discretization/spacing=1e-3 --set geometry/impactor_size=0.004,0.006,0.006
    --set geometry/column_size=0.016,0.006,0.006 --set output/plots=false)
file(REMOVE_RECURSE ${OUT})
execute_process(COMMAND ${IMPACT} ${common} --set impact/speed=300 --set solver/end_time=12e-6
                --set output/times=12e-6 --output ${OUT}/impact RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "impact failed (${rc}): ${err}")
endif()
execute_process(COMMAND ${STUDY} ${common} --set study/speeds=300 --set study/end_times=12e-6
                --set study/cases=homogeneous --set study/field_fractions=1
                --output ${OUT}/study RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "study failed (${rc}): ${err}")
endif()
file(READ ${OUT}/impact/summary.json a)
file(READ ${OUT}/study/summary.json b)
string(JSON ha GET ${a} state_hash)
string(JSON t_end GET ${a} end_time_s)
string(JSON hb GET ${b} cases 0 state_hashes 0)
if(NOT ha STREQUAL hb)
  message(FATAL_ERROR "impact workflow state ${ha} differs from the study driver's ${hb}")
endif()
if(t_end GREATER 1.20001e-5 OR t_end LESS 1.19999e-5)
  message(FATAL_ERROR "impact ended at ${t_end} s, not at end_time 1.2e-5 s")
endif()
message(STATUS "same state hash ${ha}, end time ${t_end} s")
