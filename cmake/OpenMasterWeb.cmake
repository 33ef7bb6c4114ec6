# The live page (web/): built with npm + vite at build time into ${CMAKE_BINARY_DIR}/web, where
# `openmaster replay|sim|console|follower --ui` find it (<build>/web next to <build>/apps). No
# network at run time; `npm ci` (first build only) installs the pinned package-lock.json into
# web/node_modules. Without npm the page is skipped with a message and the server serves a
# plain-text note instead.
option(OPENMASTER_BUILD_WEB "Build the live page (web/) with npm at build time" ON)
find_program(OPENMASTER_NPM npm)
if(OPENMASTER_BUILD_WEB AND NOT OPENMASTER_NPM)
  message(STATUS "npm not found: the live page (web/) is not built")
elseif(OPENMASTER_BUILD_WEB)
  set(_om_web_dir ${PROJECT_SOURCE_DIR}/web)
  set(_om_web_out ${CMAKE_BINARY_DIR}/web)
  file(GLOB_RECURSE _om_web_sources CONFIGURE_DEPENDS ${_om_web_dir}/src/*)
  add_custom_command(
    OUTPUT ${_om_web_out}/index.html
    COMMAND sh -c "[ -f node_modules/vite/package.json ] || flock /tmp/openmaster-web-npm.lock ${OPENMASTER_NPM} ci --no-audit --no-fund"
    COMMAND ${OPENMASTER_NPM} run --silent build -- --outDir ${_om_web_out} --emptyOutDir
    WORKING_DIRECTORY ${_om_web_dir}
    DEPENDS ${_om_web_sources} ${_om_web_dir}/index.html ${_om_web_dir}/package.json
            ${_om_web_dir}/package-lock.json ${_om_web_dir}/vite.config.js
    COMMENT "Building the live page (npm, vite) into ${_om_web_out}"
    VERBATIM)
  add_custom_target(openmaster_web ALL DEPENDS ${_om_web_out}/index.html)
endif()
