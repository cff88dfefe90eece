# Generated code for the API contract. Generated headers mirror the proto
# path: include "grpc/health/v1/health.grpc.pb.h", "seamnav/v1/....grpc.pb.h".
set(SEAMNAV_PROTOS grpc/health/v1/health.proto seamnav/v1/common.proto seamnav/v1/navigation.proto
                   seamnav/v1/tracks.proto seamnav/v1/maps.proto seamnav/v1/keys.proto)

set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${gen_dir})
set(gen_srcs)
set(grpc_srcs)
foreach(proto ${SEAMNAV_PROTOS})
  string(REGEX REPLACE "\\.proto$" "" base ${proto})
  set(outs ${gen_dir}/${base}.pb.cc ${gen_dir}/${base}.pb.h ${gen_dir}/${base}.grpc.pb.cc
           ${gen_dir}/${base}.grpc.pb.h)
  add_custom_command(
    OUTPUT ${outs}
    COMMAND protobuf::protoc ARGS --proto_path=${CMAKE_CURRENT_SOURCE_DIR} --cpp_out=${gen_dir}
            --grpc_out=${gen_dir} --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
            ${CMAKE_CURRENT_SOURCE_DIR}/${proto}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${proto} protobuf::protoc gRPC::grpc_cpp_plugin
    COMMENT "protoc ${proto}")
  list(APPEND gen_srcs ${gen_dir}/${base}.pb.cc)
  list(APPEND grpc_srcs ${gen_dir}/${base}.grpc.pb.cc)
endforeach()

# The messages (protobuf only: what the codec, the session engine, storage
# and the offline tools need) and the gRPC service stubs (the server and the
# online client) are separate libraries, so nothing offline links gRPC.
add_library(seamnav_proto STATIC ${gen_srcs})
target_include_directories(seamnav_proto PUBLIC ${gen_dir})
target_link_libraries(seamnav_proto PUBLIC protobuf::libprotobuf)
target_compile_features(seamnav_proto PUBLIC cxx_std_20)
add_library(seamnav_grpc STATIC ${grpc_srcs})
target_link_libraries(seamnav_grpc PUBLIC seamnav_proto gRPC::grpc++)
# Generated code is not ours to warn about.
target_compile_options(seamnav_proto PRIVATE -w)
target_compile_options(seamnav_grpc PRIVATE -w)
add_subdirectory(wire)
