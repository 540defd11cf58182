# three.js (Debian libjs-three, r111, the classic build exposing the global THREE) is bundled
# into the binary at build time: report.html inlines it and the page works offline.
find_file(MINEMAP_THREE_JS three.min.js
  PATHS /usr/share/javascript/three
  DOC "three.min.js (Debian package libjs-three) inlined into report.html"
  NO_DEFAULT_PATH)
if(NOT MINEMAP_THREE_JS OR NOT EXISTS "${MINEMAP_THREE_JS}")
  message(FATAL_ERROR
    "three.min.js not found (MINEMAP_THREE_JS='${MINEMAP_THREE_JS}'): install the Debian "
    "package libjs-three (scripts/install-deps.sh) or pass -DMINEMAP_THREE_JS=<path>")
endif()
# Generates <name>.cpp in the build folder with the bytes of <file> as <symbol>.
function(minemap_embed out_var name file symbol)
  set(cpp ${CMAKE_CURRENT_BINARY_DIR}/${name}.cpp)
  add_custom_command(OUTPUT ${cpp}
    COMMAND ${CMAKE_COMMAND} -DINPUT=${file} -DOUTPUT=${cpp} -DSYMBOL=${symbol}
            -DNAMESPACE=minemap::report::detail -P ${PROJECT_SOURCE_DIR}/cmake/EmbedFile.cmake
    DEPENDS ${file} ${PROJECT_SOURCE_DIR}/cmake/EmbedFile.cmake
    COMMENT "Bundling ${file} into the report"
    VERBATIM)
  set(${out_var} ${cpp} PARENT_SCOPE)
endfunction()
minemap_embed(three_js_cpp three_js_bundle ${MINEMAP_THREE_JS} kThreeJs)
minemap_embed(viewer_js_cpp viewer_js_bundle ${CMAKE_CURRENT_SOURCE_DIR}/viewer.js kViewerJs)
minemap_embed(report_css_cpp report_css_bundle ${CMAKE_CURRENT_SOURCE_DIR}/report.css kReportCss)

minemap_module(report
  SOURCES figure.cpp run_report.cpp html.cpp svg_plots.cpp viewer.cpp assets.cpp
          ${three_js_cpp} ${viewer_js_cpp} ${report_css_cpp}
  DEPS minemap::io opencv_imgproc)
