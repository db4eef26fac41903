cmake_minimum_required(VERSION 3.0.2)
project(where_pkg)

find_package(catkin REQUIRED COMPONENTS message_generation std_msgs geometry_msgs sensor_msgs)

catkin_python_setup()

add_message_files(FILES
  Human.msg
  DetectionArray.msg
  FusedHuman.msg
  WhereArray.msg
  Gesture.msg
)
generate_messages(DEPENDENCIES std_msgs geometry_msgs sensor_msgs)

catkin_package(CATKIN_DEPENDS message_runtime std_msgs geometry_msgs sensor_msgs)

catkin_install_python(PROGRAMS
  scripts/where_fuse
  scripts/where_sim
  scripts/where_demo
  scripts/where_fusion
  scripts/where_psn_demo
  scripts/where_sim_world
  scripts/where_unit
  scripts/where_units
  scripts/where_record_oni
  scripts/where_eval
  scripts/where_gestures
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION}
)

install(DIRECTORY config launch
  DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}
)

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  add_rostest(test/test_fusion_bad_input.test)
  add_rostest(test/test_psn_faults.test)
  add_rostest(test/test_psn.test)
  add_rostest(test/test_units.test)
  add_rostest(test/test_units_detections.test)
  add_rostest(test/test_gestures.test)
  # test_oni_psn.test needs recordings made first (oni_dir:=...); tools/test.sh makes them.
endif()
