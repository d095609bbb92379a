<mujoco model="icub_grasp">
  <compiler angle="radian"/>

  <option timestep="0.005" iterations="20" noslip_iterations="20"/>

  <visual>
    <global offwidth="800" offheight="800"/>
    <quality shadowsize="2048"/>
  </visual>

  <asset>
    <mesh name="sim_sea_2-5_root_link_prt-binary" content_type="model/stl" file="icub/meshes/sim_sea_2-5_root_link_prt-binary.stl" scale="0.001 0.001 0.001"/>
    <mesh name="sim_sea_2-5_lap_belt_1_prt-binary" content_type="model/stl" file="icub/meshes/sim_sea_2-5_lap_belt_1_prt-binary.stl" scale="0.001 0.001 0.001"/>
    <mesh name="sim_sea_2-5_lap_belt_2_prt-binary" content_type="model/stl" file="icub/meshes/sim_sea_2-5_lap_belt_2_prt-binary.stl" scale="0.001 0.001 0.001"/>
    <mesh name="sim_sea_2-5_chest_bb_prt-binary" content_type="model/stl" file="icub/meshes/sim_sea_2-5_chest_bb_prt-binary.stl" scale="0.001 0.001 0.001"/>
    <mesh name="sim_sea_2-5_neck_1_prt-binary" content_type="model/stl" file="icub/meshes/sim_sea_2-5_neck_1_prt-binary.stl" scale="0.001 0.001 0.001"/>
    <mesh name="sim_sea_2-5_neck_2_prt-binary" content_type="model/stl" file="icub/meshes/sim_sea_2-5_neck_2_prt-binary.stl" scale="0.001 0.001 0.001"/>
    <mesh name="sim_sea_2-5_head_prt-binary" content_type="model/stl" file="icub/meshes/sim_sea_2-5_head_prt-binary.stl" scale="0.001 0.001 0.001"/>
    <mesh name="sim_sea_2-5_r_shoulder_1_prt-binary" content_type="model/stl" file="icub/meshes/sim_sea_2-5_r_shoulder_1_prt-binary.stl" scale="0.001 0.001 0.001"/>
    <mesh name="sim_sea_2-5_r_shoulder_2_prt-binary" content_type="model/stl" file="icub/meshes/sim_sea_2-5_r_shoulder_2_prt-binary.stl" scale="0.001 0.001 0.001"/>
    <mesh name="sim_sea_2-5_r_upper_arm_prt-binary" content_type="model/stl" file="icub/meshes/sim_sea_2-5_r_upper_arm_prt-binary.stl" scale="0.001 0.001 0.001"/>
    <mesh name="sim_sea_2-5_r_elbow_prt-binary" content_type="model/stl" file="icub/meshes/sim_sea_2-5_r_elbow_prt-binary.stl" scale="0.001 0.001 0.001"/>
    <mesh name="sim_sea_2-5_r_elbow_prosup_prt-binary" content_type="model/stl" file="icub/meshes/sim_sea_2-5_r_elbow_prosup_prt-binary.stl" scale="0.001 0.001 0.001"/>
    <mesh name="sim_sea_2-5_r_forearm_prt-binary" content_type="model/stl" file="icub/meshes/sim_sea_2-5_r_forearm_prt-binary.stl" scale="0.001 0.001 0.001"/>
    <mesh name="sim_sea_2-5_r_wrist_pitch_prt-binary" content_type="model/stl" file="icub/meshes/sim_sea_2-5_r_wrist_pitch_prt-binary.stl" scale="0.001 0.001 0.001"/>
    <mesh name="004_sugar_box_mesh_hull_0" content_type="model/obj" file="objects/004_sugar_box_mesh/collision_0.obj"/>
    <mesh name="004_sugar_box_mesh_visual" content_type="model/obj" file="objects/004_sugar_box_mesh/visual.obj" inertia="shell"/>
  </asset>

  <worldbody>
    <camera name="front_cam" quat="-0.5 -0.5 0.5 0.5" pos="-0.75 0 1.15" fovy="70"/>
    <camera name="side_cam" quat="0.838492 0.544914 0 0" pos="-0.35 -0.75 1.2" fovy="55"/>
    <light name="top" pos="0 0 3" diffuse="0.6 0.6 0.6" type="directional"/>
    <light name="front" pos="-1.2 0 2" dir="0.529999 0 -0.847998" diffuse="0.4 0.4 0.4"/>
    <frame pos="0 0 1">
      <geom pos="-0.0364 0 0.032" quat="0.5 0.5 -0.5 -0.5" type="mesh" contype="2" rgba="0.85 0.85 0.85 1" mesh="sim_sea_2-5_root_link_prt-binary"/>
      <body name="torso_1" pos="0 0.0270463 0" quat="0.5 0.5 -0.5 -0.5">
        <inertial pos="0.0270921 0.029148 -0.0004398" quat="0.99901 0.0379433 0.00514218 -0.0226347" mass="0.67144" diaginertia="0.000409169 0.000384587 0.00029894"/>
        <joint name="torso_pitch" range="-0.38397 1.46608" actuatorfrcrange="-50000 50000" armature="0.01" damping="27.5" axis="1 0 0" limited="true"/>
        <geom pos="0.0270463 0.032 0.0364" type="mesh" contype="2" rgba="0.85 0.85 0.85 1" mesh="sim_sea_2-5_lap_belt_1_prt-binary"/>
        <body name="torso_2" pos="0.0270463 0.032 -0.0573446">
          <inertial pos="-0.000113508 0.0361525 0.0570963" quat="0.706739 0.707474 -0.000124378 0.000167074" mass="0.425685" diaginertia="0.000829234 0.000604802 0.000436517"/>
          <joint name="torso_roll" range="-0.68068 0.68068" actuatorfrcrange="-50000 50000" armature="0.01" damping="42.5" axis="0 0 -1" limited="true"/>
          <geom pos="0 0.1433 0.0386531" quat="1 0 0 0" type="mesh" contype="2" rgba="0.85 0.85 0.85 1" mesh="sim_sea_2-5_lap_belt_2_prt-binary"/>
          <body name="chest" pos="0 0.05 0.0628421">
            <inertial pos="0.000188619 0.073091 -0.0472381" quat="0.715214 -0.0122676 0.00447094 0.698784" mass="7.638" diaginertia="0.0440944 0.0430339 0.0260442"/>
            <joint name="torso_yaw" range="-1.02974 1.02974" actuatorfrcrange="-50000 50000" armature="0.01" damping="27.5" axis="0 -1 0" limited="true"/>
            <geom pos="0 0.0928 -0.024189" type="mesh" contype="2" rgba="0.85 0.85 0.85 1" mesh="sim_sea_2-5_chest_bb_prt-binary"/>
            <body name="neck_1" pos="-0.0143 0.172797 0.0053118">
              <inertial pos="0.0143706 0.006567 -0.0063842" quat="0.653136 0.273947 -0.267243 0.653412" mass="0.125793" diaginertia="0.0100094 0.01 0.0099906"/>
              <joint name="neck_pitch" range="-0.698 0.384" actuatorfrcrange="-50000 50000" armature="0.01" damping="5" axis="-1 0 0" limited="true"/>
              <geom pos="0.0143 -0.079997 -0.0295008" quat="1 0 0 0" type="mesh" contype="2" rgba="0.85 0.85 0.85 1" mesh="sim_sea_2-5_neck_1_prt-binary"/>
              <body name="neck_2" pos="0.0143 0.0095 0.0208">
                <inertial pos="-8.8573e-05 0.035225 -0.0195453" quat="0.661136 0.246639 -0.294213 0.644599" mass="0.177087" diaginertia="0.0100098 0.01 0.00999014"/>
                <joint name="neck_roll" range="-0.349 0.349" actuatorfrcrange="-50000 50000" armature="0.01" damping="5" limited="true"/>
                <geom pos="0 -0.089497 -0.0503008" quat="1 0 0 0" type="mesh" contype="2" rgba="0.85 0.85 0.85 1" mesh="sim_sea_2-5_neck_2_prt-binary"/>
                <body name="head" pos="0 -0.022344 -0.0208">
                  <inertial pos="-0.000574158 0.113511 -0.0075392" quat="0.995846 0.0892117 -0.0175278 -0.005068" mass="1.50691" diaginertia="0.00680747 0.00640004 0.00472579"/>
                  <joint name="neck_yaw" range="-0.873 0.873" actuatorfrcrange="-50000 50000" armature="0.01" damping="2.5" axis="0 1 0" limited="true"/>
                  <geom pos="0 -0.067153 -0.0295008" quat="1 0 0 0" type="mesh" contype="2" rgba="0.85 0.85 0.85 1" mesh="sim_sea_2-5_head_prt-binary"/>
                  <camera name="head_cam" target="004_sugar_box_mesh" quat="-0.0233008 0.0078341 0.982564 0.184291" pos="0.043454 0.217822 0.0835957" mode="targetbody" fovy="42.4609"/>
                </body>
              </body>
            </body>
            <body name="r_shoulder_1" pos="-0.120016 0.0928 0.0079693" quat="0 0.258819 0 0.965926">
              <inertial pos="-0.0122656 3.2e-05 -0.00321064" quat="0.923843 -0.00544345 0.382668 0.00707757" mass="0.114862" diaginertia="0.0100036 0.01 0.00999644"/>
              <joint name="r_shoulder_pitch" range="-1.66679 0.08727" actuatorfrcrange="-50000 50000" armature="0.01" damping="2.5" axis="-0.965926 0 0.258819" limited="true"/>
              <geom pos="0.0990079 0 -0.0265292" quat="1 0 0 0" type="mesh" contype="2" rgba="0.85 0.85 0.85 1" mesh="sim_sea_2-5_r_shoulder_1_prt-binary"/>
              <body name="r_shoulder_2" pos="-0.00758047 0 0.0142102" quat="0.707107 -0.183013 1.00849e-07 -0.683013">
                <inertial pos="-0.0214142 0.000271725 -0.0194402" quat="-0.0271128 0.922305 0.0516326 0.382037" mass="0.238162" diaginertia="0.0100103 0.01 0.00998966"/>
                <joint name="r_shoulder_roll" range="0 2.80649" actuatorfrcrange="-50000 50000" armature="0.01" damping="5" axis="-0.258819 0 -0.965926" limited="true"/>
                <geom pos="0.106588 2.31915e-07 -0.0407392" quat="1 0 0 0" type="mesh" contype="2" rgba="0.85 0.85 0.85 1" mesh="sim_sea_2-5_r_shoulder_2_prt-binary"/>
                <body name="r_shoulder_3" pos="-0.0253461 2.3275e-07 -0.00538765" quat="0.991445 -0.126079 -9.78946e-09 0.0337826">
                  <inertial pos="-0.0632158 8.27444e-05 0.0256137" quat="0.414102 0.578567 0.558886 0.425943" mass="1.10423" diaginertia="0.0114392 0.0113832 0.0104961"/>
                  <joint name="r_shoulder_yaw" range="-0.64577 1.74533" actuatorfrcrange="-50000 50000" armature="0.01" damping="2.5" axis="0.965926 0 -0.258819" limited="true"/>
                  <geom pos="0.131934 0 -0.0353516" quat="1 0 0 0" type="mesh" contype="2" rgba="0.85 0.85 0.85 1" mesh="sim_sea_2-5_r_upper_arm_prt-binary"/>
                  <frame pos="-0.0508973 0 0.029167" quat="0.793353 0 -0.608761 0"/>
                  <frame pos="-0.0508973 0 0.029167" quat="0.793353 0 -0.608761 0">
                    <geom pos="-0.015 0 -0.1933" quat="0.793353 0 0.608761 0" type="mesh" contype="2" rgba="0.85 0.85 0.85 1" mesh="sim_sea_2-5_r_elbow_prt-binary"/>
                    <body name="r_elbow_1" pos="0 -0.0224999 0.07926" quat="0.793353 0 0.608761 0">
                      <inertial pos="-0.00673913 0.0188019 -0.00465769" quat="0.889627 0.287374 0.352074 0.0449803" mass="0.267903" diaginertia="0.0100112 0.0100037 0.00998517"/>
                      <joint name="r_elbow" range="0.09599 1.85005" actuatorfrcrange="-50000 50000" armature="0.01" damping="5" axis="0 1 0" limited="true"/>
                      <geom pos="0.25939 0.0224999 -0.0850326" quat="1 0 0 0" type="mesh" contype="2" rgba="0.85 0.85 0.85 1" mesh="sim_sea_2-5_r_elbow_prosup_prt-binary"/>
                      <body name="r_forearm" pos="-0.0384624 0.0224999 -0.00522317">
                        <inertial pos="-0.0404391 -0.000328 0.00532733" quat="0.380022 0.595027 0.594184 0.385319" mass="0.6347" diaginertia="0.000672292 0.000601594 0.000322074"/>
                        <joint name="r_wrist_prosup" range="-0.87266 0.87266" actuatorfrcrange="-50000 50000" armature="0.01" damping="1" axis="0.965926 0 -0.258819" limited="true"/>
                        <geom pos="0.296887 0 -0.0795506" quat="1 0 0 0" type="mesh" contype="2" rgba="0.85 0.85 0.85 1" mesh="sim_sea_2-5_r_forearm_prt-binary"/>
                        <body name="r_wrist_1" pos="-0.103505 7e-06 0.0251977">
                          <inertial pos="0.000986102 -0.001176 0.00410133" quat="0.920531 -0.046124 0.381345 0.0712175" mass="0.0362615" diaginertia="0.010001 0.01 0.00999904"/>
                          <joint name="r_wrist_pitch" range="-1.13446 0.17453" actuatorfrcrange="-50000 50000" armature="0.01" damping="1" axis="0.258819 0 0.965926" limited="true"/>
                          <geom pos="0.400392 -7e-06 -0.104748" type="mesh" contype="2" rgba="0.85 0.85 0.85 1" mesh="sim_sea_2-5_r_wrist_pitch_prt-binary"/>
                          <body name="r_hand" pos="0.000634106 -0.0194999 0.00236652">
                            <inertial pos="-0.0646682 0.0056002 0.0226813" quat="-0.112385 0.892031 0.231018 0.37186" mass="0.248289" diaginertia="0.0100407 0.010002 0.00995729"/>
                            <joint name="r_wrist_yaw" range="-0.43633 0.43633" actuatorfrcrange="-50000 50000" armature="0.01" damping="1" axis="0 -1 0" limited="true"/>
                            <geom name="r_hand_palm_collision" size="0.03 0.009 0.032" pos="-0.036 0.0035 0.016" type="box" contype="2" rgba="0.2 0.2 0.2 1"/>
                            <body name="r_hand_thumb_0" pos="-0.0318492 -0.0040568 0.0192027" quat="0.0382606 0.614855 -0.0162249 0.787545">
                              <inertial pos="-0.0318492 -0.0040568 0.0192027" quat="0.0382606 0.614855 -0.0162249 0.787545" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                              <joint name="r_hand_thumb_0_joint" stiffness="0.01" range="0 1.5708" armature="0.0001" damping="5" frictionloss="0.01" limited="true"/>
                              <geom name="r_hand_thumb_0_collision" size="0.0065 0.0108" pos="0.0108 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="2" condim="4" friction="1 0.05 0.01" solref="0.01 0.5" solimp="0.95 0.95 0.01" rgba="0.9 0.9 0.9 1"/>
                              <body name="r_hand_thumb_1" pos="0.0211 0.0049 0" quat="0.707107 -0.707107 0 0">
                                <inertial pos="0.0211 0.0049 0" quat="0.707107 -0.707107 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                <joint name="r_hand_thumb_1_joint" stiffness="0.01" range="0 1.5708" armature="0.0001" damping="5" frictionloss="0.01" limited="true"/>
                                <geom name="r_hand_thumb_1_collision" size="0.0065 0.013" pos="0.013 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="2" condim="4" friction="1 0.05 0.01" solref="0.01 0.5" solimp="0.95 0.95 0.01" rgba="0.9 0.9 0.9 1"/>
                                <body name="r_hand_thumb_2" pos="0.026 0 0">
                                  <inertial pos="0.026 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                  <joint name="r_hand_thumb_2_joint" stiffness="2" range="0 1.5708" armature="0.0001" damping="5" frictionloss="0.01" limited="true"/>
                                  <geom name="r_hand_thumb_2_collision" size="0.0065 0.011" pos="0.011 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="2" condim="4" friction="1 0.05 0.01" solref="0.01 0.5" solimp="0.95 0.95 0.01" rgba="0.9 0.9 0.9 1"/>
                                  <body name="r_hand_thumb_3" pos="0.022 0 0">
                                    <inertial pos="0.022 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                    <joint name="r_hand_thumb_3_joint" stiffness="3" range="0 1.5708" armature="0.0001" damping="5" frictionloss="0.01" limited="true"/>
                                    <geom name="r_hand_thumb_3_collision" size="0.0062 0.01" pos="0.01 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="2" condim="4" priority="1" friction="3.5 0.05 0.01" solref="0.01 0.5" solimp="0.95 0.95 0.01" rgba="0.95 0.55 0.2 1"/>
                                  </body>
                                </body>
                              </body>
                            </body>
                            <body name="r_hand_index_0" pos="-0.0525584 0.0051432 0.0394733" quat="0.120133 0.114274 -0.727348 0.665939">
                              <inertial pos="-0.0525584 0.0051432 0.0394733" quat="0.120133 0.114274 -0.727348 0.665939" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                              <joint name="r_hand_index_0_joint" stiffness="0.01" range="0 0.349066" ref="0.349066" armature="0.0001" damping="5" frictionloss="0.01" limited="true"/>
                              <geom name="r_hand_index_0_collision" size="0.0065 0.00745" pos="0.00745 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="2" condim="4" friction="1 0.05 0.01" solref="0.01 0.5" solimp="0.95 0.95 0.01" rgba="0.9 0.9 0.9 1"/>
                              <body name="r_hand_index_1" pos="0.0148 0.00175 0" quat="0.707107 0.707107 0 0">
                                <inertial pos="0.0148 0.00175 0" quat="0.707107 0.707107 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                <joint name="r_hand_index_1_joint" stiffness="0.01" range="0 1.5708" armature="0.0001" damping="5" frictionloss="0.01" limited="true"/>
                                <geom name="r_hand_index_1_collision" size="0.0065 0.01295" pos="0.01295 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="2" condim="4" friction="1 0.05 0.01" solref="0.01 0.5" solimp="0.95 0.95 0.01" rgba="0.9 0.9 0.9 1"/>
                                <body name="r_hand_index_2" pos="0.0259 0 0">
                                  <inertial pos="0.0259 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                  <joint name="r_hand_index_2_joint" stiffness="2" range="0 1.5708" armature="0.0001" damping="5" frictionloss="0.01" limited="true"/>
                                  <geom name="r_hand_index_2_collision" size="0.0065 0.011" pos="0.011 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="2" condim="4" friction="1 0.05 0.01" solref="0.01 0.5" solimp="0.95 0.95 0.01" rgba="0.9 0.9 0.9 1"/>
                                  <body name="r_hand_index_3" pos="0.022 0 0">
                                    <inertial pos="0.022 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                    <joint name="r_hand_index_3_joint" stiffness="3" range="0 1.5708" armature="0.0001" damping="5" frictionloss="0.01" limited="true"/>
                                    <geom name="r_hand_index_3_collision" size="0.006 0.01" pos="0.01 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="2" condim="4" priority="1" friction="3.5 0.05 0.01" solref="0.01 0.5" solimp="0.95 0.95 0.01" rgba="0.95 0.55 0.2 1"/>
                                  </body>
                                </body>
                              </body>
                            </body>
                            <body name="r_hand_middle_0" pos="-0.0575405 0.0060432 0.023778" quat="0.092296 0.092296 -0.701057 0.701057">
                              <inertial pos="-0.0575405 0.0060432 0.023778" quat="0.092296 0.092296 -0.701057 0.701057" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                              <joint name="r_hand_middle_0_joint" stiffness="0.01" range="-0.1 0.1" armature="0.0001" damping="1000000" frictionloss="0.01" limited="true"/>
                              <geom name="r_hand_middle_0_collision" size="0.0065 0.00775" pos="0.00775 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="2" condim="4" friction="1 0.05 0.01" solref="0.01 0.5" solimp="0.95 0.95 0.01" rgba="0.9 0.9 0.9 1"/>
                              <body name="r_hand_middle_1" pos="0.0153 0.0022 0" quat="0.707107 0.707107 0 0">
                                <inertial pos="0.0153 0.0022 0" quat="0.707107 0.707107 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                <joint name="r_hand_middle_1_joint" stiffness="0.01" range="0 1.5708" armature="0.0001" damping="5" frictionloss="0.01" limited="true"/>
                                <geom name="r_hand_middle_1_collision" size="0.0065 0.0129" pos="0.0129 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="2" condim="4" friction="1 0.05 0.01" solref="0.01 0.5" solimp="0.95 0.95 0.01" rgba="0.9 0.9 0.9 1"/>
                                <body name="r_hand_middle_2" pos="0.0258 0 0">
                                  <inertial pos="0.0258 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                  <joint name="r_hand_middle_2_joint" stiffness="2" range="0 1.5708" armature="0.0001" damping="5" frictionloss="0.01" limited="true"/>
                                  <geom name="r_hand_middle_2_collision" size="0.0065 0.012" pos="0.012 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="2" condim="4" friction="1 0.05 0.01" solref="0.01 0.5" solimp="0.95 0.95 0.01" rgba="0.9 0.9 0.9 1"/>
                                  <body name="r_hand_middle_3" pos="0.024 0 0">
                                    <inertial pos="0.024 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                    <joint name="r_hand_middle_3_joint" stiffness="3" range="0 1.5708" armature="0.0001" damping="5" frictionloss="0.01" limited="true"/>
                                    <geom name="r_hand_middle_3_collision" size="0.006 0.01" pos="0.01 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="2" condim="4" priority="1" friction="3.5 0.05 0.01" solref="0.01 0.5" solimp="0.95 0.95 0.01" rgba="0.95 0.55 0.2 1"/>
                                  </body>
                                </body>
                              </body>
                            </body>
                            <body name="r_hand_ring_0" pos="-0.0606911 0.0054432 0.00865823" quat="0.0851337 0.0244894 -0.698657 0.709951">
                              <inertial pos="-0.0606911 0.0054432 0.00865823" quat="0.0851337 0.0244894 -0.698657 0.709951" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                              <joint name="r_hand_ring_0_joint" stiffness="0.01" range="-0.349066 0" ref="-0.349066" armature="0.0001" damping="5" frictionloss="0.01" limited="true"/>
                              <geom name="r_hand_ring_0_collision" size="0.0065 0.00745" pos="0.00745 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="2" condim="4" friction="1 0.05 0.01" solref="0.01 0.5" solimp="0.95 0.95 0.01" rgba="0.9 0.9 0.9 1"/>
                              <body name="r_hand_ring_1" pos="0.0148 0.00175 0" quat="0.707107 0.707107 0 0">
                                <inertial pos="0.0148 0.00175 0" quat="0.707107 0.707107 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                <joint name="r_hand_ring_1_joint" stiffness="0.01" range="0 1.5708" armature="0.0001" damping="5" frictionloss="0.01" limited="true"/>
                                <geom name="r_hand_ring_1_collision" size="0.0065 0.01295" pos="0.01295 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="2" condim="4" friction="1 0.05 0.01" solref="0.01 0.5" solimp="0.95 0.95 0.01" rgba="0.9 0.9 0.9 1"/>
                                <body name="r_hand_ring_2" pos="0.0259 0 0">
                                  <inertial pos="0.0259 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                  <joint name="r_hand_ring_2_joint" stiffness="2" range="0 1.5708" armature="0.0001" damping="5" frictionloss="1" limited="true"/>
                                  <geom name="r_hand_ring_2_collision" size="0.0065 0.011" pos="0.011 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="2" condim="4" friction="1 0.05 0.01" solref="0.01 0.5" solimp="0.95 0.95 0.01" rgba="0.9 0.9 0.9 1"/>
                                  <body name="r_hand_ring_3" pos="0.022 0 0">
                                    <inertial pos="0.022 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                    <joint name="r_hand_ring_3_joint" stiffness="3" range="0 1.5708" armature="0.0001" damping="5" frictionloss="1" limited="true"/>
                                    <geom name="r_hand_ring_3_collision" size="0.0058 0.0095" pos="0.0095 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="2" condim="4" priority="1" friction="3.5 0.05 0.01" solref="0.01 0.5" solimp="0.95 0.95 0.01" rgba="0.95 0.55 0.2 1"/>
                                  </body>
                                </body>
                              </body>
                            </body>
                            <body name="r_hand_little_0" pos="-0.063629 0.0044432 -0.0101109" quat="0.0851337 0.0244894 -0.698657 0.709951">
                              <inertial pos="-0.063629 0.0044432 -0.0101109" quat="0.0851337 0.0244894 -0.698657 0.709951" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                              <joint name="r_hand_little_0_joint" stiffness="0.01" range="-0.349066 0" ref="-0.349066" armature="0.0001" damping="5" frictionloss="0.01" limited="true"/>
                              <geom name="r_hand_little_0_collision" size="0.0065 0.00745" pos="0.00745 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="2" condim="4" friction="1 0.05 0.01" solref="0.01 0.5" solimp="0.95 0.95 0.01" rgba="0.9 0.9 0.9 1"/>
                              <body name="r_hand_little_1" pos="0.0148 -0.00175 0" quat="0.707107 0.707107 0 0">
                                <inertial pos="0.0148 -0.00175 0" quat="0.707107 0.707107 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                <joint name="r_hand_little_1_joint" stiffness="0.01" range="0 1.5708" armature="0.0001" damping="5" frictionloss="0.01" limited="true"/>
                                <geom name="r_hand_little_1_collision" size="0.0065 0.01095" pos="0.01095 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="2" condim="4" friction="1 0.05 0.01" solref="0.01 0.5" solimp="0.95 0.95 0.01" rgba="0.9 0.9 0.9 1"/>
                                <body name="r_hand_little_2" pos="0.0219 0 0">
                                  <inertial pos="0.0219 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                  <joint name="r_hand_little_2_joint" stiffness="2" range="0 1.5708" armature="0.0001" damping="5" frictionloss="1" limited="true"/>
                                  <geom name="r_hand_little_2_collision" size="0.0065 0.0095" pos="0.0095 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="2" condim="4" friction="1 0.05 0.01" solref="0.01 0.5" solimp="0.95 0.95 0.01" rgba="0.9 0.9 0.9 1"/>
                                  <body name="r_hand_little_3" pos="0.019 0 0">
                                    <inertial pos="0.019 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                    <joint name="r_hand_little_3_joint" stiffness="3" range="0 1.5708" armature="0.0001" damping="5" frictionloss="1" limited="true"/>
                                    <geom name="r_hand_little_3_collision" size="0.0055 0.0085" pos="0.0085 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="2" condim="4" priority="1" friction="3.5 0.05 0.01" solref="0.01 0.5" solimp="0.95 0.95 0.01" rgba="0.95 0.55 0.2 1"/>
                                  </body>
                                </body>
                              </body>
                            </body>
                            <frame pos="-0.0576543 -0.0055568 0.0136938" quat="0.0922959 0.0922959 -0.701057 0.701057">
                              <site name="r_hand_dh_frame_site" rgba="0 0 0 0"/>
                            </frame>
                          </body>
                        </body>
                        <frame pos="-0.102871 7e-06 0.0275642" quat="0.701057 -0.0922959 0.0922959 -0.701057"/>
                      </body>
                    </body>
                  </frame>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </frame>
    <body name="004_sugar_box_mesh" pos="-0.35 0 1.03808">
      <inertial pos="0.000285442 0.000150868 -0.000842475" quat="0.999979 0.00166755 0.00260801 0.00567327" mass="0.514" diaginertia="0.00166885 0.00139372 0.00043427"/>
      <joint name="004_sugar_box_mesh_joint" type="free"/>
      <geom name="004_sugar_box_mesh_collision_0" quat="1 0 0 0" type="mesh" conaffinity="3" condim="6" group="3" friction="0.5" solref="0.004" rgba="0.9 0.85 0.6 1" mass="0.514" mesh="004_sugar_box_mesh_hull_0"/>
      <geom name="004_sugar_box_mesh_visual" type="mesh" contype="0" conaffinity="8" group="2" rgba="0.9 0.85 0.6 1" density="0" mesh="004_sugar_box_mesh_visual"/>
    </body>
    <frame pos="-0.68 0 0.9">
      <geom name="table_collision" size="0.5 1 0.05" type="box" conaffinity="3" rgba="0.6 0.45 0.3 1"/>
    </frame>
  </worldbody>

  <tendon>
    <fixed name="r_hand_finger_tendon" springlength="0">
      <joint joint="r_hand_index_0_joint" coef="1"/>
      <joint joint="r_hand_middle_0_joint" coef="0"/>
      <joint joint="r_hand_ring_0_joint" coef="-1"/>
      <joint joint="r_hand_little_0_joint" coef="-1"/>
    </fixed>
    <fixed name="r_thumb_distal_tendon" springlength="0">
      <joint joint="r_hand_thumb_2_joint" coef="1"/>
      <joint joint="r_hand_thumb_3_joint" coef="1"/>
    </fixed>
    <fixed name="r_index_distal_tendon" springlength="0">
      <joint joint="r_hand_index_2_joint" coef="1"/>
      <joint joint="r_hand_index_3_joint" coef="1"/>
    </fixed>
    <fixed name="r_middle_distal_tendon" springlength="0">
      <joint joint="r_hand_middle_2_joint" coef="1"/>
      <joint joint="r_hand_middle_3_joint" coef="1"/>
    </fixed>
    <fixed name="r_pinky_tendon" springlength="0">
      <joint joint="r_hand_little_1_joint" coef="0.5"/>
      <joint joint="r_hand_little_2_joint" coef="0.5"/>
      <joint joint="r_hand_little_3_joint" coef="0.5"/>
      <joint joint="r_hand_ring_1_joint" coef="0.5"/>
      <joint joint="r_hand_ring_2_joint" coef="0.5"/>
      <joint joint="r_hand_ring_3_joint" coef="0.5"/>
    </fixed>
  </tendon>

  <actuator>
    <general name="r_hand_finger" tendon="r_hand_finger_tendon" ctrlrange="0 1.04667" ctrllimited="true" input="pos" biastype="affine" gainprm="25" biasprm="0 -25"/>
    <general name="r_thumb_oppose" joint="r_hand_thumb_0_joint" ctrlrange="0 1.5708" ctrllimited="true" input="pos" biastype="affine" gainprm="25" biasprm="0 -25"/>
    <general name="r_thumb_proximal" joint="r_hand_thumb_1_joint" ctrlrange="0 1.5708" ctrllimited="true" input="pos" biastype="affine" gainprm="20" biasprm="0 -20"/>
    <general name="r_thumb_distal" tendon="r_thumb_distal_tendon" ctrlrange="0 2.96556" ctrllimited="true" input="pos" biastype="affine" gainprm="20" biasprm="0 -20"/>
    <general name="r_index_proximal" joint="r_hand_index_1_joint" ctrlrange="0 1.5708" ctrllimited="true" input="pos" biastype="affine" gainprm="20" biasprm="0 -20"/>
    <general name="r_index_distal" tendon="r_index_distal_tendon" ctrlrange="0 2.96556" ctrllimited="true" input="pos" biastype="affine" gainprm="20" biasprm="0 -20"/>
    <general name="r_middle_proximal" joint="r_hand_middle_1_joint" ctrlrange="0 1.5708" ctrllimited="true" input="pos" biastype="affine" gainprm="20" biasprm="0 -20"/>
    <general name="r_middle_distal" tendon="r_middle_distal_tendon" ctrlrange="0 2.96556" ctrllimited="true" input="pos" biastype="affine" gainprm="25" biasprm="0 -25"/>
    <general name="r_pinky" tendon="r_pinky_tendon" ctrlrange="0 4.36" ctrllimited="true" input="pos" biastype="affine" gainprm="25" biasprm="0 -25"/>
    <general name="torso_pitch" joint="torso_pitch" ctrlrange="-0.38397 1.46608" ctrllimited="true" input="pos" biastype="affine" gainprm="470" biasprm="0 -470"/>
    <general name="torso_roll" joint="torso_roll" ctrlrange="-0.68068 0.68068" ctrllimited="true" input="pos" biastype="affine" gainprm="990" biasprm="0 -990"/>
    <general name="torso_yaw" joint="torso_yaw" ctrlrange="-1.02974 1.02974" ctrllimited="true" input="pos" biastype="affine" gainprm="975" biasprm="0 -975"/>
    <general name="neck_pitch" joint="neck_pitch" ctrlrange="-0.698 0.384" ctrllimited="true" input="pos" biastype="affine" gainprm="195" biasprm="0 -195"/>
    <general name="neck_roll" joint="neck_roll" ctrlrange="-0.349 0.349" ctrllimited="true" input="pos" biastype="affine" gainprm="460" biasprm="0 -460"/>
    <general name="neck_yaw" joint="neck_yaw" ctrlrange="-0.873 0.873" ctrllimited="true" input="pos" biastype="affine" gainprm="195" biasprm="0 -195"/>
    <general name="r_shoulder_pitch" joint="r_shoulder_pitch" ctrlrange="-1.66679 0.08727" ctrllimited="true" input="pos" biastype="affine" gainprm="800" biasprm="0 -800"/>
    <general name="r_shoulder_roll" joint="r_shoulder_roll" ctrlrange="0 2.80649" ctrllimited="true" input="pos" biastype="affine" gainprm="200" biasprm="0 -200"/>
    <general name="r_shoulder_yaw" joint="r_shoulder_yaw" ctrlrange="-0.64577 1.74533" ctrllimited="true" input="pos" biastype="affine" gainprm="200" biasprm="0 -200"/>
    <general name="r_elbow" joint="r_elbow" ctrlrange="0.09599 1.85005" ctrllimited="true" input="pos" biastype="affine" gainprm="200" biasprm="0 -200"/>
    <general name="r_wrist_prosup" joint="r_wrist_prosup" ctrlrange="-0.87266 0.87266" ctrllimited="true" input="pos" biastype="affine" gainprm="195" biasprm="0 -195"/>
    <general name="r_wrist_pitch" joint="r_wrist_pitch" ctrlrange="-1.13446 0.17453" ctrllimited="true" input="pos" biastype="affine" gainprm="100" biasprm="0 -100"/>
    <general name="r_wrist_yaw" joint="r_wrist_yaw" ctrlrange="-0.43633 0.43633" ctrllimited="true" input="pos" biastype="affine" gainprm="105" biasprm="0 -105"/>
  </actuator>
</mujoco>
