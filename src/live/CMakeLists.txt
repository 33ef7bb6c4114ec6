# The live view: Foxglove WebSocket server (Boost.Beast), replay of a recording into it, and the
# page's command vocabulary (JSON, nlohmann-json).
find_package(Boost 1.74 REQUIRED CONFIG COMPONENTS headers)
openmaster_add_part(live DEPS openmaster::core openmaster::record Threads::Threads
                    fmt::fmt PRIVATE_DEPS Boost::headers nlohmann_json::nlohmann_json)
