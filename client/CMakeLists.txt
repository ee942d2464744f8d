# The client library for apps that read yubi's stream: one header, ZeroMQ and JSON kept inside.
add_library(yubi_client STATIC yubi_client.cc)
target_include_directories(yubi_client PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(yubi_client PRIVATE PkgConfig::ZMQ nlohmann_json::nlohmann_json)
