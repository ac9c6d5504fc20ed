MODULE SortCell
  ! SortCell post for ABB RAPID: a SCARA of the ABB IRB 910SC class (sortcell post --target rapid)
  ! scene: scara: A 400 mm-class SCARA beside a 0.25 m/s belt, three bins beside it, nine cubes (random seed 1).
  ! robot: scara4; rax_1 shoulder_yaw [deg], rax_2 elbow_yaw [deg], rax_3 quill_z [mm], rax_4 wrist_yaw [deg]
  ! planner: sequential (seed none); value 8 (5 of 9 cubes picked); cycle time 3.633 s
  ! t = 0 s: the belt at the scene's start position, a rising edge of diConveyorTrigger
  ! vacuum: doVacuum 1 at each grip, 0 at each release
  ! timing: the \T of the MoveAbsJ and the WaitTime add up to 3.633 s
  ! MoveL and Track: MoveAbsJ through the trajectory about every 0.02 s, z0 between
  ! the trajectory off the straight joint path of each MoveAbsJ, at most
  !   MoveJ: 0.000 deg, 3.391 deg, 5.731 mm, 0.000 deg
  !   MoveL and Track: 0.076 deg, 0.091 deg, 0.392 mm, 0.000 deg
  !   between two of its samples (every 0.01 s): 0.086 deg, 0.129 deg, 0.274 mm, 0.000 deg
  CONST jointtarget jtStart := [[0.000,91.673,20.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget jt0 := [[115.711,26.710,105.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget jt2 := [[104.771,43.557,130.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget jt4 := [[101.720,47.657,130.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget jt5 := [[93.374,57.627,105.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget jt6 := [[123.062,95.282,70.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget jt8 := [[79.975,84.600,105.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget jt10 := [[72.639,89.608,130.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget jt12 := [[70.221,90.983,130.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget jt13 := [[63.065,94.241,105.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget jt14 := [[123.062,95.282,70.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget jt16 := [[60.854,75.971,105.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget jt18 := [[55.369,76.108,130.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget jt20 := [[53.664,75.854,130.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget jt21 := [[48.977,74.183,105.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget jt22 := [[-22.732,95.282,70.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget jt24 := [[16.215,101.246,105.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget jt26 := [[13.243,94.616,130.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget jt28 := [[12.528,92.133,130.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget jt29 := [[11.221,83.811,105.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget jt30 := [[-22.732,95.282,70.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget jt32 := [[26.349,80.547,105.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget jt34 := [[24.673,73.111,130.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget jt36 := [[24.382,70.263,130.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget jt37 := [[24.424,60.365,105.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget jt38 := [[-22.732,95.282,70.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];

  PROC main()
    ! before t = 0: vacuum off, to the start pose at a moderate speed
    SetDO doVacuum, 0;
    MoveAbsJ jtStart\NoEOffs, v200, fine, tool0;
    ! t = 0: the conveyor trigger's rising edge
    WaitDI diConveyorTrigger, 0;
    WaitDI diConveyorTrigger, 1;
    ! 0 MoveJ, cube c1, 0.3366 s
    MoveAbsJ jt0\NoEOffs, v1000\T:=0.337, fine, tool0;
    ! 1 Wait, cube c1, 0.0634 s
    WaitTime 0.063;
    ! 2 MoveL approach, cube c1, 0.1200 s
    MoveAbsJ [[115.036,27.852,106.852,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[113.350,30.644,111.481,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[111.143,34.169,117.500,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[108.798,37.757,123.519,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[106.598,40.981,128.148,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ jt2\NoEOffs, v1000\T:=0.020, z0, tool0;
    ! 3 Grip, cube c1, 0.0000 s
    SetDO doVacuum, 1;
    ! 4 Track, cube c1, 0.0400 s
    MoveAbsJ [[103.223,45.669,130.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ jt4\NoEOffs, v1000\T:=0.020, z0, tool0;
    ! 5 MoveL retreat, cube c1, 0.1200 s
    MoveAbsJ [[100.056,49.790,128.148,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[98.200,52.083,123.519,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[96.393,54.229,117.500,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[94.851,55.994,111.481,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[93.777,57.186,106.852,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ jt5\NoEOffs, v1000\T:=0.020, fine, tool0;
    ! 6 MoveJ, cube c1, bin plastic, 0.1318 s
    MoveAbsJ jt6\NoEOffs, v1000\T:=0.132, fine, tool0;
    ! 7 Release, cube c1, bin plastic, 0.0400 s
    SetDO doVacuum, 0;
    WaitTime 0.040;
    ! 8 MoveJ, cube c2, 0.1637 s
    MoveAbsJ jt8\NoEOffs, v1000\T:=0.163, fine, tool0;
    ! 9 Wait, cube c2, 0.0045 s
    WaitTime 0.005;
    ! 10 MoveL approach, cube c2, 0.1200 s
    MoveAbsJ [[79.599,84.887,106.852,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[78.608,85.628,111.481,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[77.210,86.634,117.500,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[75.614,87.728,123.519,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[74.023,88.759,128.148,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ jt10\NoEOffs, v1000\T:=0.020, z0, tool0;
    ! 11 Grip, cube c2, 0.0000 s
    SetDO doVacuum, 1;
    ! 12 Track, cube c2, 0.0400 s
    MoveAbsJ [[71.428,90.314,130.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ jt12\NoEOffs, v1000\T:=0.020, z0, tool0;
    ! 13 MoveL retreat, cube c2, 0.1200 s
    MoveAbsJ [[68.851,91.702,128.148,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[67.286,92.468,123.519,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[65.729,93.172,117.500,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[64.377,93.736,111.481,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[63.425,94.106,106.852,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ jt13\NoEOffs, v1000\T:=0.020, fine, tool0;
    ! 14 MoveJ, cube c2, bin plastic, 0.2039 s
    MoveAbsJ jt14\NoEOffs, v1000\T:=0.204, fine, tool0;
    ! 15 Release, cube c2, bin plastic, 0.0400 s
    SetDO doVacuum, 0;
    WaitTime 0.040;
    ! 16 MoveJ, cube c3, 0.2092 s
    MoveAbsJ jt16\NoEOffs, v1000\T:=0.209, fine, tool0;
    ! 17 Wait, cube c3, 0.0069 s
    WaitTime 0.007;
    ! 18 MoveL approach, cube c3, 0.1200 s
    MoveAbsJ [[60.562,76.011,106.852,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[59.799,76.099,111.481,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[58.735,76.181,117.500,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[57.539,76.215,123.519,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[56.368,76.186,128.148,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ jt18\NoEOffs, v1000\T:=0.020, z0, tool0;
    ! 19 Grip, cube c3, 0.0000 s
    SetDO doVacuum, 1;
    ! 20 Track, cube c3, 0.0400 s
    MoveAbsJ [[54.508,76.000,130.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ jt20\NoEOffs, v1000\T:=0.020, z0, tool0;
    ! 21 MoveL retreat, cube c3, 0.1200 s
    MoveAbsJ [[52.724,75.642,128.148,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[51.674,75.338,123.519,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[50.656,74.970,117.500,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[49.793,74.596,111.481,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[49.199,74.302,106.852,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ jt21\NoEOffs, v1000\T:=0.020, fine, tool0;
    ! 22 MoveJ, cube c3, bin wood, 0.2318 s
    MoveAbsJ jt22\NoEOffs, v1000\T:=0.232, fine, tool0;
    ! 23 Release, cube c3, bin wood, 0.0400 s
    SetDO doVacuum, 0;
    WaitTime 0.040;
    ! 24 MoveJ, cube c4, 0.1538 s
    MoveAbsJ jt24\NoEOffs, v1000\T:=0.154, fine, tool0;
    ! 25 Wait, cube c4, 0.0144 s
    WaitTime 0.014;
    ! 26 MoveL approach, cube c4, 0.1200 s
    MoveAbsJ [[16.033,100.938,106.852,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[15.571,100.110,111.481,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[14.955,98.902,117.500,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[14.304,97.464,123.519,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[13.711,95.968,128.148,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ jt26\NoEOffs, v1000\T:=0.020, z0, tool0;
    ! 27 Grip, cube c4, 0.0000 s
    SetDO doVacuum, 1;
    ! 28 Track, cube c4, 0.0400 s
    MoveAbsJ [[12.868,93.392,130.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ jt28\NoEOffs, v1000\T:=0.020, z0, tool0;
    ! 29 MoveL retreat, cube c4, 0.1200 s
    MoveAbsJ [[12.184,90.656,128.148,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[11.844,88.905,123.519,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[11.564,87.091,117.500,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[11.368,85.455,111.481,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[11.257,84.268,106.852,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ jt29\NoEOffs, v1000\T:=0.020, fine, tool0;
    ! 30 MoveJ, cube c4, bin wood, 0.1419 s
    MoveAbsJ jt30\NoEOffs, v1000\T:=0.142, fine, tool0;
    ! 31 Release, cube c4, bin wood, 0.0400 s
    SetDO doVacuum, 0;
    WaitTime 0.040;
    ! 32 MoveJ, cube c9, 0.1780 s
    MoveAbsJ jt32\NoEOffs, v1000\T:=0.178, fine, tool0;
    ! 33 Wait, cube c9, 0.0201 s
    WaitTime 0.020;
    ! 34 MoveL approach, cube c9, 0.1200 s
    MoveAbsJ [[26.236,80.206,106.852,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[25.952,79.287,111.481,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[25.584,77.941,117.500,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[25.214,76.331,123.519,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[24.900,74.645,128.148,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ jt34\NoEOffs, v1000\T:=0.020, z0, tool0;
    ! 35 Grip, cube c9, 0.0000 s
    SetDO doVacuum, 1;
    ! 36 Track, cube c9, 0.0400 s
    MoveAbsJ [[24.510,71.712,130.000,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ jt36\NoEOffs, v1000\T:=0.020, z0, tool0;
    ! 37 MoveL retreat, cube c9, 0.1200 s
    MoveAbsJ [[24.281,68.549,128.148,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[24.225,66.496,123.519,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[24.237,64.342,117.500,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[24.304,62.373,111.481,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ [[24.385,60.926,106.852,0.000,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]\NoEOffs, v1000\T:=0.020, z0, tool0;
    MoveAbsJ jt37\NoEOffs, v1000\T:=0.020, fine, tool0;
    ! 38 MoveJ, cube c9, bin wood, 0.1734 s
    MoveAbsJ jt38\NoEOffs, v1000\T:=0.173, fine, tool0;
    ! 39 Release, cube c9, bin wood, 0.0400 s
    SetDO doVacuum, 0;
    WaitTime 0.040;
  ENDPROC
ENDMODULE
