# The live view: Foxglove WebSocket server (Boost.Beast, TLS over OpenSSL), replay of a recording
# into it, the access gates (Origin, Host, session token) and the page's command vocabulary (JSON,
# nlohmann-json; public: LiveUi::access_json returns a JSON value).
find_package(Boost 1.74 REQUIRED CONFIG COMPONENTS headers)
find_package(OpenSSL REQUIRED)
openmaster_add_part(live DEPS openmaster::core openmaster::record Threads::Threads
                    fmt::fmt nlohmann_json::nlohmann_json PRIVATE_DEPS Boost::headers
                    OpenSSL::SSL OpenSSL::Crypto)
# Boost.Beast/Asio instantiations make live_server.cpp the costliest file of the sanitized test
# build (~390 s of one core at -O2 under ASan+UBSan, 2 cores for the whole tree; 233 s at -O1,
# 144 s at -O0), and the server's work (a few hundred small messages a second) does not need the
# optimizer: -O0 there.
if(OPENMASTER_SANITIZE)
  set_source_files_properties(live_server.cpp PROPERTIES COMPILE_OPTIONS -O0)
endif()
