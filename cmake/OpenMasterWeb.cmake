# The live page (web/): built with vite at build time into ${CMAKE_BINARY_DIR}/web, where
# `openmaster sim|replay --ui` find it (<build>/web next to <build>/apps). Nothing is downloaded
# at build time: the npm packages (web/package-lock.json) are installed into web/node_modules by
# scripts/install-deps (`make demo`, `make test` run it). Without them, or without node, the page
# is not built and the commands say so (the WebSocket server still runs; Foxglove can connect).
option(OPENMASTER_BUILD_WEB "Build the live page (web/) with vite at build time" ON)
find_program(OPENMASTER_NODE node)
set(_om_web_dir ${PROJECT_SOURCE_DIR}/web)
if(NOT OPENMASTER_BUILD_WEB)
  return()
elseif(NOT OPENMASTER_NODE)
  message(STATUS "node not found: the live page (web/) is not built")
elseif(NOT EXISTS ${_om_web_dir}/node_modules/vite/bin/vite.js)
  message(STATUS "web/node_modules missing: the live page is not built (run scripts/install-deps)")
else()
  set(_om_web_out ${CMAKE_BINARY_DIR}/web)
  file(GLOB_RECURSE _om_web_sources CONFIGURE_DEPENDS ${_om_web_dir}/src/*)
  add_custom_command(
    OUTPUT ${_om_web_out}/index.html
    COMMAND ${OPENMASTER_NODE} node_modules/vite/bin/vite.js build --logLevel warn
            --outDir ${_om_web_out} --emptyOutDir
    WORKING_DIRECTORY ${_om_web_dir}
    DEPENDS ${_om_web_sources} ${_om_web_dir}/index.html ${_om_web_dir}/package.json
            ${_om_web_dir}/package-lock.json ${_om_web_dir}/vite.config.js
    COMMENT "Building the live page (vite) into ${_om_web_out}"
    VERBATIM)
  add_custom_target(openmaster_web ALL DEPENDS ${_om_web_out}/index.html)
  if(TARGET openmaster)
    add_dependencies(openmaster openmaster_web)  # `make demo` builds only openmaster
  endif()
endif()
