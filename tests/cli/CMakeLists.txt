# CLI tests of the real binaries, one CTest entry per case.
set(SMPL2GS_CASES
  Good.test_help_and_version Good.test_rest_pose_vertex_mode_is_inria_layout
  Good.test_surface_mode_with_pose_index_and_mesh Good.test_pipes_stdin_to_stdout Good.test_seed_reproducible
  Bad.test_usage_errors_exit_2 Bad.test_truncated_npz Bad.test_wrong_shape Bad.test_nan_pose
  Bad.test_index_out_of_range Bad.test_missing_body_model Bad.test_body_model_with_wrong_key
  Bad.test_unwritable_output Bad.test_missing_pose_file)
foreach(case ${SMPL2GS_CASES})
  add_test(NAME cli_smpl2gs_${case}
           COMMAND ${GH_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/smpl2gs_cli_test.py $<TARGET_FILE:smpl2gs> ${case})
  set_tests_properties(cli_smpl2gs_${case} PROPERTIES ENVIRONMENT "GH_DATA_DIR=${GH_DATA_DIR}" TIMEOUT 300)
endforeach()

set(GSRENDER_CASES
  Good.test_help_and_version Good.test_orbit_outputs Good.test_rerender_from_cameras_json_is_identical
  Good.test_white_background_is_white Good.test_left_arm_on_image_right_in_front_view Good.test_video_and_toggles
  Good.test_stdin_existing_folder_and_camera_names
  Bad.test_usage_errors_exit_2 Bad.test_missing_ply Bad.test_truncated_ply Bad.test_nan_ply
  Bad.test_bad_cameras_json Bad.test_unwritable_output)
foreach(case ${GSRENDER_CASES})
  add_test(NAME cli_gsrender_${case}
           COMMAND ${GH_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/gsrender_cli_test.py
                   $<TARGET_FILE:gsrender> $<TARGET_FILE:smpl2gs> ${case})
  set_tests_properties(cli_gsrender_${case} PROPERTIES ENVIRONMENT "GH_DATA_DIR=${GH_DATA_DIR}" TIMEOUT 300)
endforeach()

set(EVALFID_CASES
  Good.test_help_and_version Good.test_features_identical_and_shifted Good.test_poses_pair_gives_fid_and_part_fid
  Good.test_markdown_and_plot_outputs Good.test_fewer_samples_than_dimensions_warns_and_regularises
  Good.test_multimodality_and_r_precision Good.test_leakage_clip_and_penetration
  Bad.test_mismatched_dimensions_names_both_files Bad.test_nan_features_name_file_and_key
  Bad.test_usage_errors_exit_2 Bad.test_parts_need_pose_features Bad.test_missing_file_and_key)
foreach(case ${EVALFID_CASES})
  add_test(NAME cli_evalfid_${case}
           COMMAND ${GH_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/evalfid_cli_test.py $<TARGET_FILE:evalfid> ${case})
  set_tests_properties(cli_evalfid_${case} PROPERTIES ENVIRONMENT "GH_DATA_DIR=${GH_DATA_DIR}" TIMEOUT 300)
endforeach()

set(PARTPARSE_CASES
  Good.test_help_and_version Good.test_npz_single_read_by_numpy Good.test_object_keys Good.test_json_output
  Good.test_stdin_batch_and_stdout_npz Good.test_stdout_json_flag_and_single_stdin
  Good.test_text_file_batch_json_and_forced_batch Good.test_embed Good.test_llm_valid_answer
  Good.test_llm_invalid_then_valid_is_retried Good.test_llm_fallback
  Bad.test_usage_errors_exit_2 Bad.test_empty_prompt Bad.test_invalid_utf8 Bad.test_unreadable_text_file Bad.test_bad_url
  Bad.test_connection_refused Bad.test_server_garbage Bad.test_schema_invalid_answers Bad.test_error_statuses
  Bad.test_server_timeout Bad.test_missing_api_key_variable Bad.test_unwritable_output Bad.test_bad_lexicon)
foreach(case ${PARTPARSE_CASES})
  add_test(NAME cli_partparse_${case}
           COMMAND ${GH_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/partparse_cli_test.py $<TARGET_FILE:partparse> ${case})
  set_tests_properties(cli_partparse_${case} PROPERTIES ENVIRONMENT "GH_DATA_DIR=${GH_DATA_DIR}" TIMEOUT 120)
endforeach()
