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
    file(STRINGS ${f} bad_includes REGEX "#include[ \t]*[<\"]rehab/(sim|human)/")
    if(bad_includes)
      message(FATAL_ERROR "layering: ${f} includes ${bad_includes}: ${module}/ must not see the "
        "plant's truth (sim/) or the simulated person (human/)")
    endif()
  endforeach()
endforeach()
