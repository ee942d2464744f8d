# The client library for apps that read yubi's stream: one header, ZeroMQ and JSON kept inside.
add_library(yubi_client STATIC yubi_client.cc)
yubi_include_root(yubi_client PUBLIC client)
target_link_libraries(yubi_client PRIVATE PkgConfig::ZMQ nlohmann_json::nlohmann_json)
