<?xml version="1.0"?>
<!-- COMAN (IIT COmpliant huMANoid), authored for this project from published model figures
     (masses, CoMs, inertias, joint origins, axes and limits of the IIT COMAN model, soft hands, no Xtion).
     Primitive shapes only: boxes sized by the bounds of the original visual geometry.
     The root link is Waist (the pelvis); the floating base is added by the loaders
     (pinocchio JointModelFreeFlyer, MuJoCo freejoint). Armature: reflected rotor inertia given by each
     transmission (mechanicalReduction^2 * rotorInertia), read by both loaders. -->
<robot name="coman">
  <mujoco><compiler fusestatic="false" discardvisual="false" strippath="true" angle="radian"/></mujoco>
  <link name="gaze">
  </link>
  <link name="base_link">
  </link>
  <link name="Waist">
    <inertial>
      <origin xyz="-0.026391145 -0.0005821636 0.052632312" rpy="0 0 0"/>
      <mass value="1.8008695"/>
      <inertia ixx="0.0051032982" ixy="-5.7170981e-05" ixz="0.0016920543" iyy="0.006241636" iyz="1.7225949e-05" izz="0.0024517762"/>
    </inertial>
    <visual>
      <origin xyz="-0.02545 0.0 0.04955" rpy="0 0 0"/>
      <geometry><box size="0.1569 0.126 0.2023"/></geometry>
    </visual>
    <collision>
      <origin xyz="-0.02545 0.0 0.04955" rpy="0 0 0"/>
      <geometry><box size="0.1569 0.126 0.2023"/></geometry>
    </collision>
  </link>
  <link name="torso">
  </link>
  <link name="DWL">
    <inertial>
      <origin xyz="0.0004299971 -0.0097650317 0.033011157" rpy="0 0 0"/>
      <mass value="0.54588774"/>
      <inertia ixx="0.00097126578" ixy="-7.2101244e-07" ixz="1.1440119e-06" iyy="0.00074686706" iyz="-0.00017450917" izz="0.00062196235"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0014" rpy="0 0 0"/>
      <geometry><box size="0.089 0.064 0.089"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.0014" rpy="0 0 0"/>
      <geometry><box size="0.089 0.064 0.089"/></geometry>
    </collision>
  </link>
  <link name="DWS">
    <inertial>
      <origin xyz="-0.0021273416 0.0033575235 -0.0010076896" rpy="0 0 0"/>
      <mass value="0.75398402"/>
      <inertia ixx="0.00034093348" ixy="-6.2120042e-06" ixz="-1.3863473e-06" iyy="0.00039581916" iyz="1.443019e-06" izz="0.00037449753"/>
    </inertial>
    <visual>
      <origin xyz="5e-05 0.0 0.00135" rpy="0 0 0"/>
      <geometry><box size="0.0881 0.1162 0.0871"/></geometry>
    </visual>
    <collision>
      <origin xyz="5e-05 0.0 0.00135" rpy="0 0 0"/>
      <geometry><box size="0.0881 0.1162 0.0871"/></geometry>
    </collision>
  </link>
  <link name="DWYTorso">
    <inertial>
      <origin xyz="-0.0358501 1.8286e-05 0.117557148" rpy="0 0 0"/>
      <mass value="6.3617175"/>
      <inertia ixx="0.034089342" ixy="-9.8308572e-06" ixz="-0.0007564929" iyy="0.030117357" iyz="6.2443771e-06" izz="0.025296582"/>
    </inertial>
    <visual>
      <origin xyz="-0.03375 0.0 0.11315" rpy="0 0 0"/>
      <geometry><box size="0.2099 0.2216 0.2539"/></geometry>
    </visual>
    <collision>
      <origin xyz="-0.03375 0.0 0.11315" rpy="0 0 0"/>
      <geometry><box size="0.2099 0.2216 0.2539"/></geometry>
    </collision>
  </link>
  <link name="l_ankle">
  </link>
  <link name="r_ankle">
  </link>
  <link name="l_sole">
  </link>
  <link name="r_sole">
  </link>
  <link name="l_toe">
  </link>
  <link name="r_toe">
  </link>
  <link name="RHipMot">
    <inertial>
      <origin xyz="-0.0003269678 -0.023587321 -0.0002649651" rpy="0 0 0"/>
      <mass value="0.89258227"/>
      <inertia ixx="0.00047672294" ixy="-3.9936567e-06" ixz="-2.4802574e-06" iyy="0.0005458038" iyz="-3.3389575e-06" izz="0.0005126859"/>
    </inertial>
    <visual>
      <origin xyz="-0.00765 -0.0496 0.03385" rpy="0 0 0"/>
      <geometry><box size="0.1099 0.082 0.0573"/></geometry>
    </visual>
    <collision>
      <origin xyz="-0.00765 -0.0496 0.03385" rpy="0 0 0"/>
      <geometry><box size="0.1099 0.082 0.0573"/></geometry>
    </collision>
  </link>
  <link name="RThighUpLeg">
    <inertial>
      <origin xyz="0.0012591632 -0.016896372 -0.058903336" rpy="0 0 0"/>
      <mass value="1.0246101"/>
      <inertia ixx="0.0009165719" ixy="-1.4449904e-06" ixz="-1.6685011e-05" iyy="0.00104849584" iyz="2.5492874e-05" izz="0.00068637197"/>
    </inertial>
    <visual>
      <origin xyz="-0.00995 -0.0054 -0.01895" rpy="0 0 0"/>
      <geometry><box size="0.1299 0.119 0.1613"/></geometry>
    </visual>
    <collision>
      <origin xyz="-0.00995 -0.0054 -0.01895" rpy="0 0 0"/>
      <geometry><box size="0.1299 0.119 0.1613"/></geometry>
    </collision>
  </link>
  <link name="RThighLowLeg">
    <inertial>
      <origin xyz="0.0009872006 0.0006703726 -0.075716843" rpy="0 0 0"/>
      <mass value="1.7001134"/>
      <inertia ixx="0.0038979546" ixy="1.7802399e-06" ixz="2.6403262e-05" iyy="0.0039360845" iyz="4.522711e-05" izz="0.00090218711"/>
    </inertial>
    <visual>
      <origin xyz="0.0 -0.00085 -0.07985" rpy="0 0 0"/>
      <geometry><box size="0.11 0.1103 0.1633"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.0 -0.00085 -0.07985" rpy="0 0 0"/>
      <geometry><box size="0.11 0.1103 0.1633"/></geometry>
    </collision>
  </link>
  <link name="RLowLeg">
    <inertial>
      <origin xyz="0.0024612666 -0.0053099614 -0.08598948" rpy="0 0 0"/>
      <mass value="1.4098179"/>
      <inertia ixx="0.0040604004" ixy="1.1227206e-05" ixz="1.2260973e-05" iyy="0.004005652855" iyz="0.00051899176" izz="0.0012414054"/>
    </inertial>
    <visual>
      <origin xyz="-0.00165 -0.00315 -0.0897" rpy="0 0 0"/>
      <geometry><box size="0.1141 0.1139 0.263"/></geometry>
    </visual>
    <collision>
      <origin xyz="-0.00165 -0.00315 -0.0897" rpy="0 0 0"/>
      <geometry><box size="0.1141 0.1139 0.263"/></geometry>
    </collision>
  </link>
  <link name="RFootmot">
    <inertial>
      <origin xyz="0.0008806728 -0.0009222488 0.0002303848" rpy="0 0 0"/>
      <mass value="0.72992131"/>
      <inertia ixx="0.00032034425" ixy="7.6346303e-06" ixz="2.5430158e-07" iyy="0.00036584358" iyz="-3.6889276e-06" izz="0.00036065156"/>
    </inertial>
    <visual>
      <origin xyz="0.00435 -0.00725 0.00175" rpy="0 0 0"/>
      <geometry><box size="0.0885 0.0745 0.0799"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.00435 -0.00725 0.00175" rpy="0 0 0"/>
      <geometry><box size="0.0885 0.0745 0.0799"/></geometry>
    </collision>
  </link>
  <link name="RFoot">
    <inertial>
      <origin xyz="0.0096921046 -0.0090460227 -0.043062308" rpy="0 0 0"/>
      <mass value="0.66646684"/>
      <inertia ixx="0.0012944808" ixy="-9.2387693e-05" ixz="0.00020080105" iyy="0.0015851846" iyz="0.00027599327" izz="0.0013326766"/>
    </inertial>
    <visual>
      <origin xyz="0.03 0.0 -0.07" rpy="0 0 0"/>
      <geometry><box size="0.2 0.1 0.04"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.03 0.0 -0.07" rpy="0 0 0"/>
      <geometry><box size="0.2 0.1 0.04"/></geometry>
    </collision>
  </link>
  <link name="LHipMot">
    <inertial>
      <origin xyz="-0.0003269678 0.023587321 -0.0002649651" rpy="0 0 0"/>
      <mass value="0.89258227"/>
      <inertia ixx="0.00047672294" ixy="3.9936567e-06" ixz="-2.4802574e-06" iyy="0.0005458038" iyz="3.3389575e-06" izz="0.0005126859"/>
    </inertial>
    <visual>
      <origin xyz="-0.00765 0.0496 0.03385" rpy="0 0 0"/>
      <geometry><box size="0.1099 0.082 0.0573"/></geometry>
    </visual>
    <collision>
      <origin xyz="-0.00765 0.0496 0.03385" rpy="0 0 0"/>
      <geometry><box size="0.1099 0.082 0.0573"/></geometry>
    </collision>
  </link>
  <link name="LThighUpLeg">
    <inertial>
      <origin xyz="0.0012591632 0.016896372 -0.058903336" rpy="0 0 0"/>
      <mass value="1.0246101"/>
      <inertia ixx="0.0009165719" ixy="1.4449904e-06" ixz="-1.6685011e-05" iyy="0.00104849584" iyz="-2.5492874e-05" izz="0.00068637197"/>
    </inertial>
    <visual>
      <origin xyz="-0.00995 0.0054 -0.01895" rpy="0 0 0"/>
      <geometry><box size="0.1299 0.119 0.1613"/></geometry>
    </visual>
    <collision>
      <origin xyz="-0.00995 0.0054 -0.01895" rpy="0 0 0"/>
      <geometry><box size="0.1299 0.119 0.1613"/></geometry>
    </collision>
  </link>
  <link name="LThighLowLeg">
    <inertial>
      <origin xyz="0.0009872006 -0.0006703726 -0.075716843" rpy="0 0 0"/>
      <mass value="1.7001134"/>
      <inertia ixx="0.0038979546" ixy="-1.7802399e-06" ixz="2.6403262e-05" iyy="0.0039360845" iyz="-4.522711e-05" izz="0.00090218711"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.00085 -0.07985" rpy="0 0 0"/>
      <geometry><box size="0.11 0.1103 0.1633"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.0 0.00085 -0.07985" rpy="0 0 0"/>
      <geometry><box size="0.11 0.1103 0.1633"/></geometry>
    </collision>
  </link>
  <link name="LLowLeg">
    <inertial>
      <origin xyz="0.0024612666 0.0053099614 -0.085989484" rpy="0 0 0"/>
      <mass value="1.4098179"/>
      <inertia ixx="0.0040604004" ixy="-1.1227206e-05" ixz="1.2260973e-05" iyy="0.004005652855" iyz="-0.00051899176" izz="0.0012414054"/>
    </inertial>
    <visual>
      <origin xyz="-0.00165 0.00315 -0.0897" rpy="0 0 0"/>
      <geometry><box size="0.1141 0.1139 0.263"/></geometry>
    </visual>
    <collision>
      <origin xyz="-0.00165 0.00315 -0.0897" rpy="0 0 0"/>
      <geometry><box size="0.1141 0.1139 0.263"/></geometry>
    </collision>
  </link>
  <link name="LFootmot">
    <inertial>
      <origin xyz="0.0008806728 0.0009222488 0.0002303848" rpy="0 0 0"/>
      <mass value="0.72992131"/>
      <inertia ixx="0.00032034425" ixy="-7.6346303e-06" ixz="2.5430158e-07" iyy="0.00036584358" iyz="3.6889276e-06" izz="0.00036065156"/>
    </inertial>
    <visual>
      <origin xyz="0.00435 0.00725 0.00175" rpy="0 0 0"/>
      <geometry><box size="0.0885 0.0745 0.0799"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.00435 0.00725 0.00175" rpy="0 0 0"/>
      <geometry><box size="0.0885 0.0745 0.0799"/></geometry>
    </collision>
  </link>
  <link name="LFoot">
    <inertial>
      <origin xyz="0.0096921046 0.0090460227 -0.043062308" rpy="0 0 0"/>
      <mass value="0.66646684"/>
      <inertia ixx="0.0012944808" ixy="9.2387693e-05" ixz="0.00020080105" iyy="0.0015851846" iyz="-0.00027599327" izz="0.0013326766"/>
    </inertial>
    <visual>
      <origin xyz="0.03 0.0 -0.07" rpy="0 0 0"/>
      <geometry><box size="0.2 0.1 0.04"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.03 0.0 -0.07" rpy="0 0 0"/>
      <geometry><box size="0.2 0.1 0.04"/></geometry>
    </collision>
  </link>
  <link name="l_foot_upper_right_link">
  </link>
  <link name="l_foot_upper_left_link">
  </link>
  <link name="l_foot_lower_right_link">
  </link>
  <link name="l_foot_lower_left_link">
  </link>
  <link name="r_foot_upper_right_link">
  </link>
  <link name="r_foot_upper_left_link">
  </link>
  <link name="r_foot_lower_right_link">
  </link>
  <link name="r_foot_lower_left_link">
  </link>
  <link name="RShp">
    <inertial>
      <origin xyz="0.0099500565 -0.038682024 0.0001644692" rpy="0 0 0"/>
      <mass value="0.56782202"/>
      <inertia ixx="0.00078337456" ixy="0.00019035768" ixz="-3.0037676e-06" iyy="0.00063399921" iyz="4.3840774e-06" izz="0.001008054"/>
    </inertial>
    <visual>
      <origin xyz="-0.0053 -0.06145 0.0014" rpy="0 0 0"/>
      <geometry><box size="0.134 0.1127 0.134"/></geometry>
    </visual>
    <collision>
      <origin xyz="-0.0053 -0.06145 0.0014" rpy="0 0 0"/>
      <geometry><box size="0.134 0.1127 0.134"/></geometry>
    </collision>
  </link>
  <link name="RShr">
    <inertial>
      <origin xyz="-0.0038936743 2.2022e-06 -0.0048616005" rpy="0 0 0"/>
      <mass value="0.77683752"/>
      <inertia ixx="0.00045812904" ixy="-2.4111086e-07" ixz="9.2521185e-06" iyy="0.00043089204" iyz="-4.721695e-07" izz="0.00034174855"/>
    </inertial>
    <visual>
      <origin xyz="-0.00835 -0.0017 0.00065" rpy="0 0 0"/>
      <geometry><box size="0.0739 0.0924 0.0915"/></geometry>
    </visual>
    <collision>
      <origin xyz="-0.00835 -0.0017 0.00065" rpy="0 0 0"/>
      <geometry><box size="0.0739 0.0924 0.0915"/></geometry>
    </collision>
  </link>
  <link name="RShy">
    <inertial>
      <origin xyz="0.0022714213 -0.0071091517 -0.057455221" rpy="0 0 0"/>
      <mass value="1.0462304"/>
      <inertia ixx="0.0030934574" ixy="6.6702837e-05" ixz="0.00030222291" iyy="0.0029181573" iyz="-0.00052663661" izz="0.00080830389"/>
    </inertial>
    <visual>
      <origin xyz="-0.00465 -0.00725 -0.08655" rpy="0 0 0"/>
      <geometry><box size="0.1047 0.1035 0.1705"/></geometry>
    </visual>
    <collision>
      <origin xyz="-0.00465 -0.00725 -0.08655" rpy="0 0 0"/>
      <geometry><box size="0.1047 0.1035 0.1705"/></geometry>
    </collision>
  </link>
  <link name="RElb">
    <inertial>
      <origin xyz="-0.000655534 -0.0009346475 -0.0009310129" rpy="0 0 0"/>
      <mass value="0.63306933"/>
      <inertia ixx="0.00022599075" ixy="-2.637647e-07" ixz="-9.8007285e-06" iyy="0.00027781302" iyz="-2.0435288e-06" izz="0.00021878992"/>
    </inertial>
    <visual>
      <origin xyz="-0.0073 0.0 -0.00525" rpy="0 0 0"/>
      <geometry><box size="0.0874 0.072 0.0835"/></geometry>
    </visual>
    <collision>
      <origin xyz="-0.0073 0.0 -0.00525" rpy="0 0 0"/>
      <geometry><box size="0.0874 0.072 0.0835"/></geometry>
    </collision>
  </link>
  <link name="LShp">
    <inertial>
      <origin xyz="0.0099500565 0.038682024 0.0001644692" rpy="0 0 0"/>
      <mass value="0.56782202"/>
      <inertia ixx="0.00078337456" ixy="-0.00019035768" ixz="-3.0037676e-06" iyy="0.00063399921" iyz="-4.3840774e-06" izz="0.001008054"/>
    </inertial>
    <visual>
      <origin xyz="-0.0053 0.06145 0.0014" rpy="0 0 0"/>
      <geometry><box size="0.134 0.1127 0.134"/></geometry>
    </visual>
    <collision>
      <origin xyz="-0.0053 0.06145 0.0014" rpy="0 0 0"/>
      <geometry><box size="0.134 0.1127 0.134"/></geometry>
    </collision>
  </link>
  <link name="LShr">
    <inertial>
      <origin xyz="-0.0038936743 -2.2022e-06 -0.0048616005" rpy="0 0 0"/>
      <mass value="0.77683752"/>
      <inertia ixx="0.00045812904" ixy="2.4111086e-07" ixz="9.2521185e-06" iyy="0.00043089204" iyz="4.721695e-07" izz="0.00034174855"/>
    </inertial>
    <visual>
      <origin xyz="-0.00835 0.0017 0.00065" rpy="0 0 0"/>
      <geometry><box size="0.0739 0.0924 0.0915"/></geometry>
    </visual>
    <collision>
      <origin xyz="-0.00835 0.0017 0.00065" rpy="0 0 0"/>
      <geometry><box size="0.0739 0.0924 0.0915"/></geometry>
    </collision>
  </link>
  <link name="LShy">
    <inertial>
      <origin xyz="0.0022714213 0.0071091517 -0.057455221" rpy="0 0 0"/>
      <mass value="1.0462304"/>
      <inertia ixx="0.0030934574" ixy="-6.6702837e-05" ixz="0.00030222291" iyy="0.0029181573" iyz="0.00052663661" izz="0.00080830389"/>
    </inertial>
    <visual>
      <origin xyz="-0.00465 0.00725 -0.08655" rpy="0 0 0"/>
      <geometry><box size="0.1047 0.1035 0.1705"/></geometry>
    </visual>
    <collision>
      <origin xyz="-0.00465 0.00725 -0.08655" rpy="0 0 0"/>
      <geometry><box size="0.1047 0.1035 0.1705"/></geometry>
    </collision>
  </link>
  <link name="LElb">
    <inertial>
      <origin xyz="-0.000655534 0.0009346475 -0.0009310129" rpy="0 0 0"/>
      <mass value="0.63306933"/>
      <inertia ixx="0.00022599075" ixy="2.637647e-07" ixz="-9.8007285e-06" iyy="0.00027781302" iyz="2.0435288e-06" izz="0.00021878992"/>
    </inertial>
    <visual>
      <origin xyz="-0.0073 0.0 -0.00525" rpy="0 0 0"/>
      <geometry><box size="0.0874 0.072 0.0835"/></geometry>
    </visual>
    <collision>
      <origin xyz="-0.0073 0.0 -0.00525" rpy="0 0 0"/>
      <geometry><box size="0.0874 0.072 0.0835"/></geometry>
    </collision>
  </link>
  <link name="l_wrist">
  </link>
  <link name="r_wrist">
  </link>
  <link name="LForearm">
    <inertial>
      <origin xyz="0.0 0.0 -0.0282" rpy="0 0 0"/>
      <mass value="0.93351655"/>
      <inertia ixx="0.001" ixy="0.0" ixz="0.0" iyy="0.001" iyz="0.0" izz="0.001"/>
    </inertial>
    <visual>
      <origin xyz="-0.007 5e-05 -0.01395" rpy="0 0 0"/>
      <geometry><box size="0.1142 0.1083 0.1651"/></geometry>
    </visual>
    <collision>
      <origin xyz="-0.007 5e-05 -0.01395" rpy="0 0 0"/>
      <geometry><box size="0.1142 0.1083 0.1651"/></geometry>
    </collision>
  </link>
  <link name="LWrMot2">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.26070556"/>
      <inertia ixx="0.000132" ixy="0.0" ixz="0.0" iyy="0.000132" iyz="0.0" izz="5.213e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.0059 0.0034 -0.0003" rpy="0 0 0"/>
      <geometry><box size="0.0786 0.0478 0.0374"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.0059 0.0034 -0.0003" rpy="0 0 0"/>
      <geometry><box size="0.0786 0.0478 0.0374"/></geometry>
    </collision>
  </link>
  <link name="LWrMot3">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.054007518"/>
      <inertia ixx="2.16e-05" ixy="0.0" ixz="0.0" iyy="2.16e-05" iyz="0.0" izz="2.16e-05"/>
    </inertial>
    <visual>
      <origin xyz="-0.0012 0.0 -0.005" rpy="0 0 0"/>
      <geometry><box size="0.0724 0.0394 0.054"/></geometry>
    </visual>
    <collision>
      <origin xyz="-0.0012 0.0 -0.005" rpy="0 0 0"/>
      <geometry><box size="0.0724 0.0394 0.054"/></geometry>
    </collision>
  </link>
  <link name="RForearm">
    <inertial>
      <origin xyz="0.0 0.0 -0.0282" rpy="0 0 0"/>
      <mass value="0.93351655"/>
      <inertia ixx="0.001" ixy="0.0" ixz="0.0" iyy="0.001" iyz="0.0" izz="0.001"/>
    </inertial>
    <visual>
      <origin xyz="-0.007 5e-05 -0.01395" rpy="0 0 0"/>
      <geometry><box size="0.1142 0.1083 0.1651"/></geometry>
    </visual>
    <collision>
      <origin xyz="-0.007 5e-05 -0.01395" rpy="0 0 0"/>
      <geometry><box size="0.1142 0.1083 0.1651"/></geometry>
    </collision>
  </link>
  <link name="RWrMot2">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.26070556"/>
      <inertia ixx="0.000132" ixy="0.0" ixz="0.0" iyy="0.000132" iyz="0.0" izz="5.213e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.0059 0.0034 -0.0003" rpy="0 0 0"/>
      <geometry><box size="0.0786 0.0478 0.0374"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.0059 0.0034 -0.0003" rpy="0 0 0"/>
      <geometry><box size="0.0786 0.0478 0.0374"/></geometry>
    </collision>
  </link>
  <link name="RWrMot3">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.054007518"/>
      <inertia ixx="2.16e-05" ixy="0.0" ixz="0.0" iyy="2.16e-05" iyz="0.0" izz="2.16e-05"/>
    </inertial>
    <visual>
      <origin xyz="-0.0012 0.0 -0.005" rpy="0 0 0"/>
      <geometry><box size="0.0724 0.0394 0.054"/></geometry>
    </visual>
    <collision>
      <origin xyz="-0.0012 0.0 -0.005" rpy="0 0 0"/>
      <geometry><box size="0.0724 0.0394 0.054"/></geometry>
    </collision>
  </link>
  <link name="l_arm_ft">
  </link>
  <link name="r_arm_ft">
  </link>
  <link name="l_leg_ft">
  </link>
  <link name="r_leg_ft">
  </link>
  <link name="RSoftHand">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.001" ixy="0.0" ixz="0.0" iyy="0.001" iyz="0.0" izz="0.001"/>
    </inertial>
    <visual>
      <origin xyz="0.03105 -0.0023 -0.0462" rpy="0 0 0"/>
      <geometry><box size="0.1811 0.0438 0.1694"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.03105 -0.0023 -0.0462" rpy="0 0 0"/>
      <geometry><box size="0.1811 0.0438 0.1694"/></geometry>
    </collision>
  </link>
  <link name="LSoftHand">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.001" ixy="0.0" ixz="0.0" iyy="0.001" iyz="0.0" izz="0.001"/>
    </inertial>
    <visual>
      <origin xyz="0.03105 0.0023 -0.0462" rpy="0 0 0"/>
      <geometry><box size="0.1811 0.0438 0.1694"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.03105 0.0023 -0.0462" rpy="0 0 0"/>
      <geometry><box size="0.1811 0.0438 0.1694"/></geometry>
    </collision>
  </link>
  <link name="l_hand_upper_right_link">
  </link>
  <link name="l_hand_upper_left_link">
  </link>
  <link name="l_hand_lower_right_link">
  </link>
  <link name="l_hand_lower_left_link">
  </link>
  <link name="r_hand_upper_right_link">
  </link>
  <link name="r_hand_upper_left_link">
  </link>
  <link name="r_hand_lower_right_link">
  </link>
  <link name="r_hand_lower_left_link">
  </link>
  <link name="imu_link">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="1e-06" ixy="0.0" ixz="0.0" iyy="1e-06" iyz="0.0" izz="1e-06"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <geometry><box size="0.01 0.01 0.01"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <geometry><box size="0.01 0.01 0.01"/></geometry>
    </collision>
  </link>
  <joint name="gaze_joint" type="fixed">
    <parent link="torso"/>
    <child link="gaze"/>
    <origin xyz="0.0 0.0 0.1" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="base_joint" type="fixed">
    <parent link="Waist"/>
    <child link="base_link"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="torso_joint" type="fixed">
    <parent link="DWYTorso"/>
    <child link="torso"/>
    <origin xyz="-0.014976504 0.0 0.15770847" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="WaistLat" type="revolute">
    <parent link="Waist"/>
    <child link="DWL"/>
    <origin xyz="0.020281504 0.0 0.11912053" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.9396926208 0.0 0.3420201433"/>
    <limit lower="-0.5236" upper="0.5235" velocity="4.0" effort="50.0"/>
    <dynamics damping="3.0" friction="0.0"/>
  </joint>
  <joint name="WaistSag" type="revolute">
    <parent link="DWL"/>
    <child link="DWS"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-0.3491" upper="0.8727" velocity="4.0" effort="50.0"/>
    <dynamics damping="3.0" friction="0.0"/>
  </joint>
  <joint name="WaistYaw" type="revolute">
    <parent link="DWS"/>
    <child link="DWYTorso"/>
    <origin xyz="0.0 0.0 0.04749999" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-1.3963" upper="1.3962" velocity="4.0" effort="50.0"/>
    <dynamics damping="3.0" friction="0.0"/>
  </joint>
  <joint name="RHipSag" type="revolute">
    <parent link="Waist"/>
    <child link="RHipMot"/>
    <origin xyz="0.0 -0.023 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-1.9199" upper="0.7854" velocity="4.0" effort="50.0"/>
    <dynamics damping="3.0" friction="0.0"/>
  </joint>
  <joint name="RHipLat" type="revolute">
    <parent link="RHipMot"/>
    <child link="RThighUpLeg"/>
    <origin xyz="0.0 -0.0496 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-1.0472" upper="0.4363" velocity="4.0" effort="50.0"/>
    <dynamics damping="3.0" friction="0.0"/>
  </joint>
  <joint name="RHipYaw" type="revolute">
    <parent link="RThighUpLeg"/>
    <child link="RThighLowLeg"/>
    <origin xyz="0.0 0.0 -0.1024" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-0.8727" upper="0.8727" velocity="4.0" effort="50.0"/>
    <dynamics damping="3.0" friction="0.0"/>
  </joint>
  <joint name="RKneeSag" type="revolute">
    <parent link="RThighLowLeg"/>
    <child link="RLowLeg"/>
    <origin xyz="0.0 0.0 -0.1234" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-0.1745" upper="1.9199" velocity="4.0" effort="50.0"/>
    <dynamics damping="3.0" friction="0.0"/>
  </joint>
  <joint name="RAnkLat" type="revolute">
    <parent link="RLowLeg"/>
    <child link="RFootmot"/>
    <origin xyz="0.0 0.0 -0.201" rpy="0.0 0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-0.6109" upper="0.6109" velocity="4.0" effort="50.0"/>
    <dynamics damping="3.0" friction="0.0"/>
  </joint>
  <joint name="RAnkSag" type="revolute">
    <parent link="RFootmot"/>
    <child link="RFoot"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-1.2217" upper="1.2217" velocity="4.0" effort="50.0"/>
    <dynamics damping="3.0" friction="0.0"/>
  </joint>
  <joint name="LHipSag" type="revolute">
    <parent link="Waist"/>
    <child link="LHipMot"/>
    <origin xyz="0.0 0.023 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-1.9199" upper="0.7854" velocity="4.0" effort="50.0"/>
    <dynamics damping="3.0" friction="0.0"/>
  </joint>
  <joint name="LHipLat" type="revolute">
    <parent link="LHipMot"/>
    <child link="LThighUpLeg"/>
    <origin xyz="0.0 0.0496 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-0.4363" upper="1.0472" velocity="4.0" effort="50.0"/>
    <dynamics damping="3.0" friction="0.0"/>
  </joint>
  <joint name="LHipYaw" type="revolute">
    <parent link="LThighUpLeg"/>
    <child link="LThighLowLeg"/>
    <origin xyz="0.0 0.0 -0.1024" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-0.8727" upper="0.8727" velocity="4.0" effort="50.0"/>
    <dynamics damping="3.0" friction="0.0"/>
  </joint>
  <joint name="LKneeSag" type="revolute">
    <parent link="LThighLowLeg"/>
    <child link="LLowLeg"/>
    <origin xyz="0.0 0.0 -0.1234" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-0.1745" upper="1.9199" velocity="4.0" effort="50.0"/>
    <dynamics damping="3.0" friction="0.0"/>
  </joint>
  <joint name="LAnkLat" type="revolute">
    <parent link="LLowLeg"/>
    <child link="LFootmot"/>
    <origin xyz="0.0 0.0 -0.201" rpy="0.0 0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-0.6109" upper="0.6109" velocity="4.0" effort="50.0"/>
    <dynamics damping="3.0" friction="0.0"/>
  </joint>
  <joint name="LAnkSag" type="revolute">
    <parent link="LFootmot"/>
    <child link="LFoot"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-1.2217" upper="1.2217" velocity="4.0" effort="50.0"/>
    <dynamics damping="3.0" friction="0.0"/>
  </joint>
  <joint name="l_ankle_joint" type="fixed">
    <parent link="LFoot"/>
    <child link="l_ankle"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="r_ankle_joint" type="fixed">
    <parent link="RFoot"/>
    <child link="r_ankle"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="l_sole_joint" type="fixed">
    <parent link="LFoot"/>
    <child link="l_sole"/>
    <origin xyz="0.0 0.0 -0.09" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="r_sole_joint" type="fixed">
    <parent link="RFoot"/>
    <child link="r_sole"/>
    <origin xyz="0.0 0.0 -0.09" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="l_toe_joint" type="fixed">
    <parent link="l_sole"/>
    <child link="l_toe"/>
    <origin xyz="0.13 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="r_toe_joint" type="fixed">
    <parent link="r_sole"/>
    <child link="r_toe"/>
    <origin xyz="0.13 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="l_foot_upper_right_joint" type="fixed">
    <parent link="l_sole"/>
    <child link="l_foot_upper_right_link"/>
    <origin xyz="0.13 -0.05 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="l_foot_upper_left_joint" type="fixed">
    <parent link="l_sole"/>
    <child link="l_foot_upper_left_link"/>
    <origin xyz="0.13 0.05 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="l_foot_lower_right_joint" type="fixed">
    <parent link="l_sole"/>
    <child link="l_foot_lower_right_link"/>
    <origin xyz="-0.07 -0.05 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="l_foot_lower_left_joint" type="fixed">
    <parent link="l_sole"/>
    <child link="l_foot_lower_left_link"/>
    <origin xyz="-0.07 0.05 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="r_foot_upper_right_joint" type="fixed">
    <parent link="r_sole"/>
    <child link="r_foot_upper_right_link"/>
    <origin xyz="0.13 -0.05 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="r_foot_upper_left_joint" type="fixed">
    <parent link="r_sole"/>
    <child link="r_foot_upper_left_link"/>
    <origin xyz="0.13 0.05 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="r_foot_lower_right_joint" type="fixed">
    <parent link="r_sole"/>
    <child link="r_foot_lower_right_link"/>
    <origin xyz="-0.07 -0.05 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="r_foot_lower_left_joint" type="fixed">
    <parent link="r_sole"/>
    <child link="r_foot_lower_left_link"/>
    <origin xyz="-0.07 0.05 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="RShSag" type="revolute">
    <parent link="DWYTorso"/>
    <child link="RShp"/>
    <origin xyz="-0.014976504 -0.0825 0.15770847" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-3.4034" upper="1.6581" velocity="4.0" effort="50.0"/>
    <dynamics damping="3.0" friction="0.0"/>
  </joint>
  <joint name="RShLat" type="revolute">
    <parent link="RShp"/>
    <child link="RShr"/>
    <origin xyz="0.0 -0.0733 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-2.094" upper="0.31415" velocity="4.0" effort="50.0"/>
    <dynamics damping="3.0" friction="0.0"/>
  </joint>
  <joint name="RShYaw" type="revolute">
    <parent link="RShr"/>
    <child link="RShy"/>
    <origin xyz="0.0 0.0 -0.04480847" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-1.5708" upper="1.5708" velocity="4.0" effort="50.0"/>
    <dynamics damping="3.0" friction="0.0"/>
  </joint>
  <joint name="RElbj" type="revolute">
    <parent link="RShy"/>
    <child link="RElb"/>
    <origin xyz="0.015 0.0 -0.13519153" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-2.3562" upper="0.0" velocity="4.0" effort="50.0"/>
    <dynamics damping="3.0" friction="0.0"/>
  </joint>
  <joint name="LShSag" type="revolute">
    <parent link="DWYTorso"/>
    <child link="LShp"/>
    <origin xyz="-0.014976504 0.0825 0.15770847" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-3.4034" upper="1.6581" velocity="4.0" effort="50.0"/>
    <dynamics damping="3.0" friction="0.0"/>
  </joint>
  <joint name="LShLat" type="revolute">
    <parent link="LShp"/>
    <child link="LShr"/>
    <origin xyz="0.0 0.0733 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-0.31415" upper="2.094" velocity="4.0" effort="50.0"/>
    <dynamics damping="3.0" friction="0.0"/>
  </joint>
  <joint name="LShYaw" type="revolute">
    <parent link="LShr"/>
    <child link="LShy"/>
    <origin xyz="0.0 0.0 -0.04480847" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-1.5708" upper="1.5708" velocity="4.0" effort="50.0"/>
    <dynamics damping="3.0" friction="0.0"/>
  </joint>
  <joint name="LElbj" type="revolute">
    <parent link="LShy"/>
    <child link="LElb"/>
    <origin xyz="0.015 0.0 -0.13519153" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-2.3562" upper="0.0" velocity="4.0" effort="50.0"/>
    <dynamics damping="3.0" friction="0.0"/>
  </joint>
  <joint name="LForearmPlate" type="revolute">
    <parent link="LElb"/>
    <child link="LForearm"/>
    <origin xyz="-0.015 0.0 -0.1078" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-1.5708" upper="1.5708" velocity="4.0" effort="5.0"/>
    <dynamics damping="0.03" friction="0.0"/>
  </joint>
  <joint name="LWrj1" type="revolute">
    <parent link="LForearm"/>
    <child link="LWrMot2"/>
    <origin xyz="0.0 0.0 -0.08688" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-0.524" upper="0.524" velocity="4.0" effort="5.0"/>
    <dynamics damping="0.03" friction="0.0"/>
  </joint>
  <joint name="LWrj2" type="revolute">
    <parent link="LWrMot2"/>
    <child link="LWrMot3"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-0.785375" upper="1.395" velocity="4.0" effort="5.0"/>
    <dynamics damping="0.03" friction="0.0"/>
  </joint>
  <joint name="l_wrist_joint" type="fixed">
    <parent link="LWrMot3"/>
    <child link="l_wrist"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="RForearmPlate" type="revolute">
    <parent link="RElb"/>
    <child link="RForearm"/>
    <origin xyz="-0.015 0.0 -0.1078" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-1.5708" upper="1.5708" velocity="4.0" effort="5.0"/>
    <dynamics damping="0.03" friction="0.0"/>
  </joint>
  <joint name="RWrj1" type="revolute">
    <parent link="RForearm"/>
    <child link="RWrMot2"/>
    <origin xyz="0.0 0.0 -0.08688" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-0.524" upper="0.524" velocity="4.0" effort="5.0"/>
    <dynamics damping="0.03" friction="0.0"/>
  </joint>
  <joint name="RWrj2" type="revolute">
    <parent link="RWrMot2"/>
    <child link="RWrMot3"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-1.395" upper="0.785375" velocity="4.0" effort="5.0"/>
    <dynamics damping="0.03" friction="0.0"/>
  </joint>
  <joint name="r_wrist_joint" type="fixed">
    <parent link="RWrMot3"/>
    <child link="r_wrist"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="l_arm_ft_joint" type="fixed">
    <parent link="LForearm"/>
    <child link="l_arm_ft"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="r_arm_ft_joint" type="fixed">
    <parent link="RForearm"/>
    <child link="r_arm_ft"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="l_leg_ft_joint" type="fixed">
    <parent link="LFoot"/>
    <child link="l_leg_ft"/>
    <origin xyz="0.0 0.0 -0.065" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="r_leg_ft_joint" type="fixed">
    <parent link="RFoot"/>
    <child link="r_leg_ft"/>
    <origin xyz="0.0 0.0 -0.065" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="r_handj" type="fixed">
    <parent link="RWrMot3"/>
    <child link="RSoftHand"/>
    <origin xyz="0.0 0.0 -0.07" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="l_handj" type="fixed">
    <parent link="LWrMot3"/>
    <child link="LSoftHand"/>
    <origin xyz="0.0 0.0 -0.07" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="l_hand_upper_right_joint" type="fixed">
    <parent link="LSoftHand"/>
    <child link="l_hand_upper_right_link"/>
    <origin xyz="0.04 0.0 -0.03" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="l_hand_upper_left_joint" type="fixed">
    <parent link="LSoftHand"/>
    <child link="l_hand_upper_left_link"/>
    <origin xyz="0.04 0.0 0.03" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="l_hand_lower_right_joint" type="fixed">
    <parent link="LSoftHand"/>
    <child link="l_hand_lower_right_link"/>
    <origin xyz="-0.04 0.0 -0.03" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="l_hand_lower_left_joint" type="fixed">
    <parent link="LSoftHand"/>
    <child link="l_hand_lower_left_link"/>
    <origin xyz="-0.04 0.0 0.03" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="r_hand_upper_right_joint" type="fixed">
    <parent link="RSoftHand"/>
    <child link="r_hand_upper_right_link"/>
    <origin xyz="0.04 0.0 -0.03" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="r_hand_upper_left_joint" type="fixed">
    <parent link="RSoftHand"/>
    <child link="r_hand_upper_left_link"/>
    <origin xyz="0.04 0.0 0.03" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="r_hand_lower_right_joint" type="fixed">
    <parent link="RSoftHand"/>
    <child link="r_hand_lower_right_link"/>
    <origin xyz="-0.04 0.0 -0.03" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="r_hand_lower_left_joint" type="fixed">
    <parent link="RSoftHand"/>
    <child link="r_hand_lower_left_link"/>
    <origin xyz="-0.04 0.0 0.03" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="imu_joint" type="fixed">
    <parent link="Waist"/>
    <child link="imu_link"/>
    <origin xyz="-0.072 -0.0068 0.044" rpy="1.570796327 0.0 1.570796327"/>
  </joint>
  <transmission name="WaistLat_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="WaistLat"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="WaistLat_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>2e-06</rotorInertia></actuator>
  </transmission>
  <transmission name="WaistSag_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="WaistSag"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="WaistSag_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>2e-06</rotorInertia></actuator>
  </transmission>
  <transmission name="WaistYaw_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="WaistYaw"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="WaistYaw_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>2e-06</rotorInertia></actuator>
  </transmission>
  <transmission name="RHipSag_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="RHipSag"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="RHipSag_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>2e-06</rotorInertia></actuator>
  </transmission>
  <transmission name="RHipLat_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="RHipLat"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="RHipLat_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>2e-06</rotorInertia></actuator>
  </transmission>
  <transmission name="RHipYaw_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="RHipYaw"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="RHipYaw_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>2e-06</rotorInertia></actuator>
  </transmission>
  <transmission name="RKneeSag_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="RKneeSag"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="RKneeSag_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>2e-06</rotorInertia></actuator>
  </transmission>
  <transmission name="RAnkLat_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="RAnkLat"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="RAnkLat_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>2e-06</rotorInertia></actuator>
  </transmission>
  <transmission name="RAnkSag_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="RAnkSag"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="RAnkSag_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>2e-06</rotorInertia></actuator>
  </transmission>
  <transmission name="LHipSag_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="LHipSag"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="LHipSag_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>2e-06</rotorInertia></actuator>
  </transmission>
  <transmission name="LHipLat_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="LHipLat"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="LHipLat_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>2e-06</rotorInertia></actuator>
  </transmission>
  <transmission name="LHipYaw_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="LHipYaw"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="LHipYaw_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>2e-06</rotorInertia></actuator>
  </transmission>
  <transmission name="LKneeSag_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="LKneeSag"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="LKneeSag_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>2e-06</rotorInertia></actuator>
  </transmission>
  <transmission name="LAnkLat_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="LAnkLat"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="LAnkLat_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>2e-06</rotorInertia></actuator>
  </transmission>
  <transmission name="LAnkSag_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="LAnkSag"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="LAnkSag_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>2e-06</rotorInertia></actuator>
  </transmission>
  <transmission name="RShSag_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="RShSag"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="RShSag_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>2e-06</rotorInertia></actuator>
  </transmission>
  <transmission name="RShLat_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="RShLat"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="RShLat_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>2e-06</rotorInertia></actuator>
  </transmission>
  <transmission name="RShYaw_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="RShYaw"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="RShYaw_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>2e-06</rotorInertia></actuator>
  </transmission>
  <transmission name="RElbj_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="RElbj"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="RElbj_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>2e-06</rotorInertia></actuator>
  </transmission>
  <transmission name="LShSag_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="LShSag"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="LShSag_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>2e-06</rotorInertia></actuator>
  </transmission>
  <transmission name="LShLat_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="LShLat"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="LShLat_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>2e-06</rotorInertia></actuator>
  </transmission>
  <transmission name="LShYaw_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="LShYaw"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="LShYaw_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>2e-06</rotorInertia></actuator>
  </transmission>
  <transmission name="LElbj_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="LElbj"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="LElbj_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>2e-06</rotorInertia></actuator>
  </transmission>
  <transmission name="LForearmPlate_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="LForearmPlate"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="LForearmPlate_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>5e-07</rotorInertia></actuator>
  </transmission>
  <transmission name="LWrj1_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="LWrj1"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="LWrj1_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>5e-07</rotorInertia></actuator>
  </transmission>
  <transmission name="LWrj2_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="LWrj2"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="LWrj2_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>5e-07</rotorInertia></actuator>
  </transmission>
  <transmission name="RForearmPlate_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="RForearmPlate"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="RForearmPlate_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>5e-07</rotorInertia></actuator>
  </transmission>
  <transmission name="RWrj1_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="RWrj1"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="RWrj1_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>5e-07</rotorInertia></actuator>
  </transmission>
  <transmission name="RWrj2_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="RWrj2"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="RWrj2_motor"><mechanicalReduction>100</mechanicalReduction><rotorInertia>5e-07</rotorInertia></actuator>
  </transmission>
</robot>
