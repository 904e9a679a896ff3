add_subdirectory(smpl2gs)
add_subdirectory(gsrender)
add_subdirectory(evalfid)
add_subdirectory(partparse)
