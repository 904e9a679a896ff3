add_subdirectory(smpl2gs)
