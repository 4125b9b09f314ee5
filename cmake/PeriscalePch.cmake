# Precompiled deal.II headers (PERISCALE_PCH): a target whose sources include deal.II gets its
# headers precompiled once instead of parsed in every source (~5 s each on the CI machine).
# periscale_pch(TARGET HEADER...)
function(periscale_pch target)
  if(PERISCALE_PCH)
    target_precompile_headers(${target} PRIVATE ${ARGN})
  endif()
endfunction()
