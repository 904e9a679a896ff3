# Google Benchmark binaries; `make bench` runs them all through bench/run.sh.
add_executable(smpl2gs_bench smpl2gs_bench.cpp)
target_link_libraries(smpl2gs_bench PRIVATE gh_body benchmark::benchmark)
target_compile_definitions(smpl2gs_bench PRIVATE GH_DATA_DIR="${GH_DATA_DIR}")
add_executable(splat_bench splat_bench.cpp)
target_link_libraries(splat_bench PRIVATE gh_splat gh_body benchmark::benchmark)
target_compile_definitions(splat_bench PRIVATE GH_DATA_DIR="${GH_DATA_DIR}")
