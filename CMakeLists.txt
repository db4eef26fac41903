cmake_minimum_required(VERSION 3.0.2)
project(where_pkg)

find_package(catkin REQUIRED COMPONENTS message_generation std_msgs geometry_msgs sensor_msgs
  dynamic_reconfigure)

catkin_python_setup()

add_message_files(FILES
  Human.msg
  DetectionArray.msg
  FusedHuman.msg
  WhereArray.msg
  Gesture.msg
)
generate_messages(DEPENDENCIES std_msgs geometry_msgs sensor_msgs)
# where_fusion's live settings: where_pkg.cfg.FusionConfig, for rqt_reconfigure and dynparam.
generate_dynamic_reconfigure_options(cfg/Fusion.cfg)

catkin_package(CATKIN_DEPENDS message_runtime std_msgs geometry_msgs sensor_msgs
  dynamic_reconfigure)

set(WHERE_SCRIPTS where_fuse where_sim where_demo where_fusion where_psn_demo
  where_sim_world where_unit where_units where_record_oni where_eval where_gestures)
set(script_paths "")
foreach(script ${WHERE_SCRIPTS})
  list(APPEND script_paths scripts/${script})
endforeach()
catkin_install_python(PROGRAMS ${script_paths}
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION}
)
# catkin_install_python leaves "#!/usr/bin/env python3", which runs whatever python3 is
# first on the user's PATH (often one without rospy); name the interpreter ROS was built
# for, as the devel space's wrappers do.
install(CODE "
  foreach(script ${WHERE_SCRIPTS})
    set(path \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION}/\${script}\")
    file(READ \"\${path}\" body)
    string(REGEX REPLACE \"^#![^\\n]*\" \"#!${PYTHON_EXECUTABLE}\" body \"\${body}\")
    file(WRITE \"\${path}\" \"\${body}\")
  endforeach()
")

install(DIRECTORY config launch
  DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}
)
# The paper's figure scenes (where_demo) and the tests' scenarios, at the same place
# relative to the package as in a checkout (where_pkg/paths.py).
install(DIRECTORY test/scenarios
  DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}/test
)

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  add_rostest(test/test_fusion_bad_input.test)
  add_rostest(test/test_psn_faults.test)
  add_rostest(test/test_psn.test)
  add_rostest(test/test_units.test)
  add_rostest(test/test_units_detections.test)
  add_rostest(test/test_gestures.test)
  add_rostest(test/test_gestures_wave.test)
  add_rostest(test/test_gestures_dwell.test)
  add_rostest(test/test_gestures_approach.test)
  # test_oni_psn.test needs recordings made first (oni_dir:=...); tools/test.sh makes them.
endif()
