# Build-time layering check (configure step): controllers, estimators and identification never
# see the plant's truth or the simulated person. No source or header under control/, estimation/
# or identification/ may include a header of sim/ (the plant and its truth) or human/ (the
# simulated person); the rigid-body models a controller may assume live in model/.
set(REHAB_TRUTH_BLIND_MODULES control estimation identification)
foreach(module ${REHAB_TRUTH_BLIND_MODULES})
  file(GLOB_RECURSE layer_files
    ${CMAKE_SOURCE_DIR}/src/${module}/*.cpp ${CMAKE_SOURCE_DIR}/src/${module}/*.hpp
    ${CMAKE_SOURCE_DIR}/include/rehab/${module}/*.hpp)
  foreach(f ${layer_files})
    file(STRINGS ${f} bad_includes
      REGEX "#include[ \t]*[<\"]rehab/((sim|human)/|core/simulation_hook\\.hpp)")
    if(bad_includes)
      message(FATAL_ERROR "layering: ${f} includes ${bad_includes}: ${module}/ must not see the "
        "plant's truth (sim/, core/simulation_hook.hpp) or the simulated person (human/)")
    endif()
  endforeach()
endforeach()

# runtime/ is the same code on hardware: nothing under it includes sim/ or human/ (the simulated
# ends of the transport and of the real-time loop's test tick are task/sim_server.hpp and
# task/hold_tick.hpp, above both).
file(GLOB_RECURSE runtime_files ${CMAKE_SOURCE_DIR}/src/runtime/*.cpp
  ${CMAKE_SOURCE_DIR}/src/runtime/*.hpp ${CMAKE_SOURCE_DIR}/include/rehab/runtime/*.hpp)
foreach(f ${runtime_files})
  file(STRINGS ${f} bad_includes REGEX "#include[ \t]*[<\"]rehab/(sim|human)/")
  if(bad_includes)
    message(FATAL_ERROR "layering: ${f} includes ${bad_includes}: runtime/ must not include "
      "sim/ or human/ (it is the same code on hardware)")
  endif()
endforeach()
