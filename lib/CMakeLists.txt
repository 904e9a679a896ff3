# One library, one static target per module. Modules see each other as "module/header.h".
add_subdirectory(io)
add_subdirectory(cli)
add_subdirectory(body)
add_subdirectory(splat)
add_subdirectory(eval)
add_subdirectory(text)
add_subdirectory(parse)
