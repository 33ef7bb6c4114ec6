# The live view: Foxglove WebSocket server (Boost.Beast, TLS over OpenSSL), replay of a recording
# into it, the access gates (Origin, Host, session token) and the page's command vocabulary (JSON,
# nlohmann-json; public: LiveUi::access_json returns a JSON value).
find_package(Boost 1.74 REQUIRED CONFIG COMPONENTS headers)
find_package(OpenSSL REQUIRED)
openmaster_add_part(live DEPS openmaster::core openmaster::record Threads::Threads
                    fmt::fmt nlohmann_json::nlohmann_json PRIVATE_DEPS Boost::headers
                    OpenSSL::SSL OpenSSL::Crypto)
