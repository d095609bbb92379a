<mujoco model="icub_right">
  <!--
    iCub v2.5 upper body (torso, head, right arm; from icub-models, CC BY-SA 4.0: LICENSE, README.md) with gpayn's
    articulated right hand, its tendons and the 22 position servos (CHANGELOG.md). A scene_<object>.xml in assets/
    includes it: MuJoCo resolves its mesh paths from the scene's folder, and the scene names the head camera's file
    (model asset "head_cam"): that camera turns towards the scene's object, a name MJCF cannot pass into an included
    file. Shared values are <default> classes: edit one to change every geom, joint, site or servo of that class in
    every scene. Generated from envs/robot by python -m envs.export_assets, which checks that each scene compiles to
    the model the env builds (and reports a hand edit here as a file that differs from the code).
  -->

  <compiler angle="radian" fusestatic="true" discardvisual="true"/>

  <default>
    <default class="icub_right">
      <geom contype="2"/>
      <default class="upper_body">
        <joint armature="0.01" limited="true"/>
        <geom type="mesh" rgba="0.85 0.85 0.85 1"/>
        <general ctrllimited="true" input="pos" biastype="affine"/>
      </default>
      <default class="hand">
        <site size="0.005 0 0" rgba="0 0 0 0"/>
        <general ctrllimited="true" input="pos" biastype="affine"/>
        <default class="palm">
          <geom type="box" rgba="0.2 0.2 0.2 1"/>
        </default>
        <default class="phalanx">
          <joint stiffness="0.01" armature="0.0001" damping="5" frictionloss="0.01" limited="true"/>
          <geom type="capsule" condim="4" friction="1 0.05 0.01" solref="0.01 0.5" solimp="0.95 0.95 0.01" rgba="0.9 0.9 0.9 1"/>
          <default class="fingertip">
            <joint stiffness="3"/>
            <geom priority="1" friction="3.5" rgba="0.95 0.55 0.2 1"/>
          </default>
        </default>
      </default>
    </default>
  </default>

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
  </asset>

  <worldbody>
    <body name="root_link" pos="0 0 1">
      <inertial pos="0.02488209999999999 0.00010394699999999017 -0.04408060000000001" quat="0.6989658886642522 0.6978070998562613 -0.11120044760197548 0.11021069969430286" mass="5.09143" diaginertia="0.025468415008695972 0.019655218776700845 0.0139678662146032"/>
      <geom class="upper_body" pos="-0.036399999999999995 0 0.032" quat="0.5000000000000002 0.5 -0.4999999999999998 -0.5" mesh="sim_sea_2-5_root_link_prt-binary"/>
      <body name="torso_1" pos="0 0.027046299999999992 0" quat="0.5000000000000002 0.5 -0.4999999999999998 -0.5">
        <inertial pos="0.027092135899999998 0.02914798 -0.00043979999999999714" quat="0.9990102765249815 0.03794330930413816 0.005142178572969281 -0.022634722796054805" mass="0.67144" diaginertia="0.0004091692192086417 0.00038458685992287024 0.0002989399208684881"/>
        <joint name="torso_pitch" class="upper_body" range="-0.38397 1.46608" actuatorfrcrange="-50000 50000" damping="27.5" axis="1 0 0"/>
        <geom class="upper_body" pos="0.027046299809264998 0.03199999999999968 0.036400000000000286" mesh="sim_sea_2-5_lap_belt_1_prt-binary"/>
        <body name="torso_2" pos="0.027046299809264998 0.032 -0.05734460000000001">
          <inertial pos="-0.00011350780926499999 0.036152500000000004 0.05709630000000001" quat="0.706739384522751 0.707473956397429 -0.00012437841746932936 0.00016707418227275258" mass="0.425685" diaginertia="0.0008292340395647108 0.0006048021434733619 0.0004365168169619272"/>
          <joint name="torso_roll" class="upper_body" range="-0.68068 0.68068" actuatorfrcrange="-50000 50000" damping="42.5" axis="0 0 -1"/>
          <geom class="upper_body" pos="0 0.1433 0.03865310000000001" mesh="sim_sea_2-5_lap_belt_2_prt-binary"/>
          <body name="chest" pos="0 0.05 0.06284210000000001">
            <inertial pos="0.000188619190735 0.07309099999999999 -0.047238100000000005" quat="0.7152136438216696 -0.012267624885138705 0.004470939365084902 0.6987839149352277" mass="7.638" diaginertia="0.04409435974938203 0.04303387224664078 0.02604415341174448"/>
            <joint name="torso_yaw" class="upper_body" range="-1.02974 1.02974" actuatorfrcrange="-50000 50000" damping="27.5" axis="0 -1 0"/>
            <geom class="upper_body" pos="0 0.09280000000000001 -0.024189000000000002" mesh="sim_sea_2-5_chest_bb_prt-binary"/>
            <body name="neck_1" pos="-0.014299999809265 0.17279699999999998 0.005311800000000002">
              <inertial pos="0.0143705608 0.006567000000000017 -0.006384200000000003" quat="0.6531358267105932 0.27394722143380335 -0.2672427858921229 0.6534124311064101" mass="0.125793" diaginertia="0.01000939727029544 0.010000000645736027 0.009990602083968562"/>
              <joint name="neck_pitch" class="upper_body" range="-0.698 0.384" actuatorfrcrange="-50000 50000" damping="5" axis="-1 0 0"/>
              <geom class="upper_body" pos="0.014299999809265 -0.07999699999999998 -0.029500800000000004" mesh="sim_sea_2-5_neck_1_prt-binary"/>
              <body name="neck_2" pos="0.014299999809265 0.009500000000000008 0.020799969999999997">
                <inertial pos="-8.8573009265e-05 0.03522499999999998 -0.01954527" quat="0.661135633902211 0.24663921643912662 -0.294212947196743 0.6445987218423763" mass="0.177087" diaginertia="0.01000981492759629 0.01000004990126942 0.009990135171134316"/>
                <joint name="neck_roll" class="upper_body" range="-0.349 0.349" actuatorfrcrange="-50000 50000" damping="5"/>
                <geom class="upper_body" pos="0 -0.089497 -0.05030077" mesh="sim_sea_2-5_neck_2_prt-binary"/>
                <body name="head" pos="0 -0.022344000000000003 -0.020799969999999997">
                  <inertial pos="-0.000574157809265 0.11351100000000003 -0.007539199999999999" quat="0.9958455492940602 0.08921172497436389 -0.017527847204970845 -0.005068002631207324" mass="1.50691" diaginertia="0.006807469871601113 0.0064000408663068414 0.004725789262092073"/>
                  <joint name="neck_yaw" class="upper_body" range="-0.873 0.873" actuatorfrcrange="-50000 50000" damping="2.5" axis="0 1 0"/>
                  <geom class="upper_body" pos="0 -0.06715299999999999 -0.029500800000000004" mesh="sim_sea_2-5_head_prt-binary"/>
                  <frame name="head_cam_mount" pos="0.043454 0.217822 0.0835957" quat="-0.023300799965018743 0.007834099988238745 0.982564298524886 0.18429079972332607">
                    <attach model="head_cam" frame="head_cam" prefix=""/>
                  </frame>
                </body>
              </body>
            </body>
            <body name="r_shoulder_1" pos="-0.12001599980926501 0.09280000000000001 0.007969299999999999" quat="5.914589771160105e-17 0.2588190973560824 -1.5848098956766675e-17 0.9659258122877671">
              <inertial pos="-0.012265601413295815 3.200000000000425e-05 -0.003210642904490607" quat="0.9238427018382708 -0.005443453150084361 0.38266818407112135 0.007077568627533958" mass="0.114862" diaginertia="0.01000355654240214 0.0100000005695557 0.00999644288804218"/>
              <joint name="r_shoulder_pitch" class="upper_body" range="-1.66679 0.08727" actuatorfrcrange="-50000 50000" damping="2.5" axis="-0.9659257753743975 0 0.2588192351185841"/>
              <geom class="upper_body" pos="0.09900792530759175 0 -0.026529248755802246" mesh="sim_sea_2-5_r_shoulder_1_prt-binary"/>
              <body name="r_shoulder_2" pos="-0.007580465732273667 0 0.014210246363868029" quat="0.7071067833497523 -0.18301273828118658 1.0084915427754915e-07 -0.6830126899023021">
                <inertial pos="-0.021414170943809915 0.00027172527255134304 -0.019440234453461297" quat="-0.02711284942587966 0.9223051147276452 0.05163256393370086 0.3820369708351154" mass="0.238162" diaginertia="0.010010314776833397 0.010000025824672926 0.009989659398493654"/>
                <joint name="r_shoulder_roll" class="upper_body" range="0 2.80649" actuatorfrcrange="-50000 50000" damping="5" axis="-0.2588189595935754 -2.0285223095611877e-17 -0.9659258492011169"/>
                <geom class="upper_body" pos="0.10658780856753214 2.3191471541783582e-07 -0.04073921211753291" mesh="sim_sea_2-5_r_shoulder_2_prt-binary"/>
                <body name="r_shoulder_3" pos="-0.025346071323150046 2.3275042730641626e-07 -0.0053876480645656255" quat="0.9914448671512494 -0.12607858111228137 -9.789460392491123e-09 0.033782640278038886">
                  <inertial pos="-0.026762076687111974 -6.999999999979245e-06 0.014699920771321831" quat="0.002337487481022915 0.923870059731843 0.003878443872173898 0.3826795089320728" mass="0.35913" diaginertia="0.010049448466017848 0.009999996124180614 0.009950555409801581"/>
                  <joint name="r_shoulder_yaw" class="upper_body" range="-0.64577 1.74533" actuatorfrcrange="-50000 50000" damping="2.5" axis="0.9659258438815126 -2.220446049250313e-16 -0.2588189794466167"/>
                  <geom class="upper_body" pos="0.13193387916408805 0 -0.03535156676465449" mesh="sim_sea_2-5_r_upper_arm_prt-binary"/>
                  <body name="r_arm_ft" pos="-0.05089730176650909 0 0.029167029620599215" quat="0.793353319601871 0 -0.6087614559716239 0">
                    </body>
                  <body name="r_upper_arm" pos="-0.05089730176650909 0 0.029167029620599215" quat="0.793353319601871 0 -0.6087614559716239 0">
                    <inertial pos="-0.006087 0.0001260000000000011 0.029312099999999987" quat="0.6992282940721039 -0.13887707974260233 -0.13510213070287647 0.6881426914316003" mass="0.745104" diaginertia="0.0006685119342945327 0.0006007513557883171 0.0005080047099171506"/>
                    <geom class="upper_body" pos="-0.014999999999999994 0 -0.19329999999999997" quat="0.7933533196018709 0 0.608761455971624 0" mesh="sim_sea_2-5_r_elbow_prt-binary"/>
                    <body name="r_elbow_1" pos="0 -0.022499900000000003 0.07925999999999998" quat="0.793353319601871 0 0.6087614559716239 0">
                      <inertial pos="-0.006739129328428656 0.018801899999999996 -0.004657692361536201" quat="0.8896274171032564 0.2873743979215061 0.3520735530584619 0.04498030006826" mass="0.267903" diaginertia="0.01001117489346487 0.010003650388818414 0.009985174717716708"/>
                      <joint name="r_elbow" class="upper_body" range="0.09599 1.85005" actuatorfrcrange="-50000 50000" damping="5" axis="2.220446049250313e-16 1.0000000000000002 0"/>
                      <geom class="upper_body" pos="0.25939046331664584 0.022499899999999948 -0.08503258869619254" mesh="sim_sea_2-5_r_elbow_prosup_prt-binary"/>
                      <body name="r_forearm" pos="-0.0384624299026574 0.022499900000000017 -0.0052231681940338075">
                        <inertial pos="-0.04043911338861204 -0.00032799999999999496 0.005327334483865201" quat="0.380022443169991 0.5950270098745261 0.5941840709870432 0.38531946484983004" mass="0.6347" diaginertia="0.0006722920038209108 0.0006015939849412011 0.0003220740112378895"/>
                        <joint name="r_wrist_prosup" class="upper_body" range="-0.87266 0.87266" actuatorfrcrange="-50000 50000" damping="1" axis="0.9659258438815126 -2.220446049250313e-16 -0.2588189794466167"/>
                        <geom class="upper_body" pos="0.29688696737542175 0 -0.07955060152271212" mesh="sim_sea_2-5_r_forearm_prt-binary"/>
                        <body name="r_forearm_dh_frame" pos="-0.1028711023733811 7.000000000020878e-06 0.027564221311064674" quat="0.7010573877867474 -0.09229593181512337 0.09229593181512338 -0.7010573877867475">
                          </body>
                        <body name="r_wrist_1" pos="-0.1035052088730253 7.000000000020878e-06 0.02519770299355497">
                          <inertial pos="0.0009861019555474082 -0.0011759999999999826 0.004101327367239241" quat="0.9205305746642672 -0.046124038853816246 0.3813451262658508 0.07121747553352333" mass="0.0362615" diaginertia="0.010000953321239334 0.010000010196018021 0.009999036482742654"/>
                          <joint name="r_wrist_pitch" class="upper_body" range="-1.13446 0.17453" actuatorfrcrange="-50000 50000" damping="1" axis="0.2588189794466167 0 0.9659258438815124"/>
                          <geom class="upper_body" pos="0.40039217624844703 -7.0000000000763896e-06 -0.1047483045162671" mesh="sim_sea_2-5_r_wrist_pitch_prt-binary"/>
                          <body name="r_hand" pos="0.0006341064996442103 -0.0194999 0.002366518317509704">
                            <inertial pos="-0.0646681637170268 0.005600200000000041 0.022681294091780244" quat="-0.11238480506610565 0.8920314430463945 0.23101831466781636 0.3718603212160003" mass="0.248289" diaginertia="0.010040681594584136 0.010002028835459718 0.009957289569956167"/>
                            <joint name="r_wrist_yaw" class="upper_body" range="-0.43633 0.43633" actuatorfrcrange="-50000 50000" damping="1" axis="-2.220446049250313e-16 -1.0000000000000002 0"/>
                            <geom name="r_hand_palm_collision" class="palm" size="0.03 0.009 0.032" pos="-0.036 0.0035 0.016"/>
                            <body name="r_hand_dh_frame" pos="-0.05765429784284365 -0.005556799999999987 0.013693832308330513" quat="0.09229593181512326 0.09229593181512327 -0.7010573877867474 0.7010573877867475">
                              <site name="r_hand_dh_frame_site" class="hand"/>
                            </body>
                            <body name="r_hand_thumb_0" pos="-0.0318492 -0.0040568 0.0192027" quat="0.03826058242036889 0.6148547174920391 -0.016224892545131105 0.7875446381460149">
                              <inertial pos="-0.0318492 -0.0040568 0.0192027" quat="0.03826058242036889 0.6148547174920391 -0.016224892545131105 0.7875446381460149" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                              <joint name="r_hand_thumb_0_joint" class="phalanx" range="0 1.5708"/>
                              <geom name="r_hand_thumb_0_collision" class="phalanx" size="0.0065 0.0108" pos="0.0108 0 0" quat="0.7071067811865476 0 -0.7071067811865475 0"/>
                              <body name="r_hand_thumb_1" pos="0.0211 0.0049 0" quat="0.7071067811865475 -0.7071067811865475 0 0">
                                <inertial pos="0.0211 0.0049 0" quat="0.7071067811865475 -0.7071067811865475 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                <joint name="r_hand_thumb_1_joint" class="phalanx" range="0 1.5708"/>
                                <geom name="r_hand_thumb_1_collision" class="phalanx" size="0.0065 0.013" pos="0.013 0 0" quat="0.7071067811865476 0 -0.7071067811865475 0"/>
                                <body name="r_hand_thumb_2" pos="0.026 0 0">
                                  <inertial pos="0.026 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                  <joint name="r_hand_thumb_2_joint" class="phalanx" stiffness="2" range="0 1.5708"/>
                                  <geom name="r_hand_thumb_2_collision" class="phalanx" size="0.0065 0.011" pos="0.011 0 0" quat="0.7071067811865476 0 -0.7071067811865475 0"/>
                                  <body name="r_hand_thumb_3" pos="0.022 0 0">
                                    <inertial pos="0.022 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                    <joint name="r_hand_thumb_3_joint" class="fingertip" range="0 1.5708"/>
                                    <geom name="r_hand_thumb_3_collision" class="fingertip" size="0.0062 0.01" pos="0.01 0 0" quat="0.7071067811865476 0 -0.7071067811865475 0"/>
                                  </body>
                                </body>
                              </body>
                            </body>
                            <body name="r_hand_index_0" pos="-0.0525584 0.0051432 0.0394733" quat="0.12013297900135778 0.1142739800254814 -0.7273478728632397 0.665938883597223">
                              <inertial pos="-0.0525584 0.0051432 0.0394733" quat="0.12013297900135778 0.1142739800254814 -0.7273478728632397 0.665938883597223" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                              <joint name="r_hand_index_0_joint" class="phalanx" range="0 0.349066" ref="0.349066"/>
                              <geom name="r_hand_index_0_collision" class="phalanx" size="0.0065 0.00745" pos="0.00745 0 0" quat="0.7071067811865476 0 -0.7071067811865475 0"/>
                              <body name="r_hand_index_1" pos="0.0148 0.00175 0" quat="0.7071067811865475 0.7071067811865475 0 0">
                                <inertial pos="0.0148 0.00175 0" quat="0.7071067811865475 0.7071067811865475 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                <joint name="r_hand_index_1_joint" class="phalanx" range="0 1.5708"/>
                                <geom name="r_hand_index_1_collision" class="phalanx" size="0.0065 0.01295" pos="0.01295 0 0" quat="0.7071067811865476 0 -0.7071067811865475 0"/>
                                <body name="r_hand_index_2" pos="0.0259 0 0">
                                  <inertial pos="0.0259 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                  <joint name="r_hand_index_2_joint" class="phalanx" stiffness="2" range="0 1.5708"/>
                                  <geom name="r_hand_index_2_collision" class="phalanx" size="0.0065 0.011" pos="0.011 0 0" quat="0.7071067811865476 0 -0.7071067811865475 0"/>
                                  <body name="r_hand_index_3" pos="0.022 0 0">
                                    <inertial pos="0.022 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                    <joint name="r_hand_index_3_joint" class="fingertip" range="0 1.5708"/>
                                    <geom name="r_hand_index_3_collision" class="fingertip" size="0.006 0.01" pos="0.01 0 0" quat="0.7071067811865476 0 -0.7071067811865475 0"/>
                                  </body>
                                </body>
                              </body>
                            </body>
                            <body name="r_hand_middle_0" pos="-0.0575405 0.0060432 0.023778" quat="0.09229595072533221 0.09229595072533221 -0.7010573852971717 0.7010573852971717">
                              <inertial pos="-0.0575405 0.0060432 0.023778" quat="0.09229595072533221 0.09229595072533221 -0.7010573852971717 0.7010573852971717" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                              <joint name="r_hand_middle_0_joint" class="phalanx" range="-0.1 0.1" damping="1000000"/>
                              <geom name="r_hand_middle_0_collision" class="phalanx" size="0.0065 0.00775" pos="0.00775 0 0" quat="0.7071067811865476 0 -0.7071067811865475 0"/>
                              <body name="r_hand_middle_1" pos="0.0153 0.0022 0" quat="0.7071067811865475 0.7071067811865475 0 0">
                                <inertial pos="0.0153 0.0022 0" quat="0.7071067811865475 0.7071067811865475 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                <joint name="r_hand_middle_1_joint" class="phalanx" range="0 1.5708"/>
                                <geom name="r_hand_middle_1_collision" class="phalanx" size="0.0065 0.0129" pos="0.0129 0 0" quat="0.7071067811865476 0 -0.7071067811865475 0"/>
                                <body name="r_hand_middle_2" pos="0.0258 0 0">
                                  <inertial pos="0.0258 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                  <joint name="r_hand_middle_2_joint" class="phalanx" stiffness="2" range="0 1.5708"/>
                                  <geom name="r_hand_middle_2_collision" class="phalanx" size="0.0065 0.012" pos="0.012 0 0" quat="0.7071067811865476 0 -0.7071067811865475 0"/>
                                  <body name="r_hand_middle_3" pos="0.024 0 0">
                                    <inertial pos="0.024 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                    <joint name="r_hand_middle_3_joint" class="fingertip" range="0 1.5708"/>
                                    <geom name="r_hand_middle_3_collision" class="fingertip" size="0.006 0.01" pos="0.01 0 0" quat="0.7071067811865476 0 -0.7071067811865475 0"/>
                                  </body>
                                </body>
                              </body>
                            </body>
                            <body name="r_hand_ring_0" pos="-0.0606911 0.0054432 0.00865823" quat="0.08513372112857254 0.02448940607780543 -0.6986571733934399 0.7099511761963969">
                              <inertial pos="-0.0606911 0.0054432 0.00865823" quat="0.08513372112857254 0.02448940607780543 -0.6986571733934399 0.7099511761963969" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                              <joint name="r_hand_ring_0_joint" class="phalanx" range="-0.349066 0" ref="-0.349066"/>
                              <geom name="r_hand_ring_0_collision" class="phalanx" size="0.0065 0.00745" pos="0.00745 0 0" quat="0.7071067811865476 0 -0.7071067811865475 0"/>
                              <body name="r_hand_ring_1" pos="0.0148 0.00175 0" quat="0.7071067811865475 0.7071067811865475 0 0">
                                <inertial pos="0.0148 0.00175 0" quat="0.7071067811865475 0.7071067811865475 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                <joint name="r_hand_ring_1_joint" class="phalanx" range="0 1.5708"/>
                                <geom name="r_hand_ring_1_collision" class="phalanx" size="0.0065 0.01295" pos="0.01295 0 0" quat="0.7071067811865476 0 -0.7071067811865475 0"/>
                                <body name="r_hand_ring_2" pos="0.0259 0 0">
                                  <inertial pos="0.0259 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                  <joint name="r_hand_ring_2_joint" class="phalanx" stiffness="2" range="0 1.5708" frictionloss="1"/>
                                  <geom name="r_hand_ring_2_collision" class="phalanx" size="0.0065 0.011" pos="0.011 0 0" quat="0.7071067811865476 0 -0.7071067811865475 0"/>
                                  <body name="r_hand_ring_3" pos="0.022 0 0">
                                    <inertial pos="0.022 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                    <joint name="r_hand_ring_3_joint" class="fingertip" range="0 1.5708" frictionloss="1"/>
                                    <geom name="r_hand_ring_3_collision" class="fingertip" size="0.0058 0.0095" pos="0.0095 0 0" quat="0.7071067811865476 0 -0.7071067811865475 0"/>
                                  </body>
                                </body>
                              </body>
                            </body>
                            <body name="r_hand_little_0" pos="-0.063629 0.0044432 -0.0101109" quat="0.08513372112857254 0.02448940607780543 -0.6986571733934399 0.7099511761963969">
                              <inertial pos="-0.063629 0.0044432 -0.0101109" quat="0.08513372112857254 0.02448940607780543 -0.6986571733934399 0.7099511761963969" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                              <joint name="r_hand_little_0_joint" class="phalanx" range="-0.349066 0" ref="-0.349066"/>
                              <geom name="r_hand_little_0_collision" class="phalanx" size="0.0065 0.00745" pos="0.00745 0 0" quat="0.7071067811865476 0 -0.7071067811865475 0"/>
                              <body name="r_hand_little_1" pos="0.0148 -0.00175 0" quat="0.7071067811865475 0.7071067811865475 0 0">
                                <inertial pos="0.0148 -0.00175 0" quat="0.7071067811865475 0.7071067811865475 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                <joint name="r_hand_little_1_joint" class="phalanx" range="0 1.5708"/>
                                <geom name="r_hand_little_1_collision" class="phalanx" size="0.0065 0.01095" pos="0.01095 0 0" quat="0.7071067811865476 0 -0.7071067811865475 0"/>
                                <body name="r_hand_little_2" pos="0.0219 0 0">
                                  <inertial pos="0.0219 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                  <joint name="r_hand_little_2_joint" class="phalanx" stiffness="2" range="0 1.5708" frictionloss="1"/>
                                  <geom name="r_hand_little_2_collision" class="phalanx" size="0.0065 0.0095" pos="0.0095 0 0" quat="0.7071067811865476 0 -0.7071067811865475 0"/>
                                  <body name="r_hand_little_3" pos="0.019 0 0">
                                    <inertial pos="0.019 0 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
                                    <joint name="r_hand_little_3_joint" class="fingertip" range="0 1.5708" frictionloss="1"/>
                                    <geom name="r_hand_little_3_collision" class="fingertip" size="0.0055 0.0085" pos="0.0085 0 0" quat="0.7071067811865476 0 -0.7071067811865475 0"/>
                                  </body>
                                </body>
                              </body>
                            </body>
                          </body>
                        </body>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="base_link">
        </body>
    </body>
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
    <general name="r_hand_finger" class="hand" tendon="r_hand_finger_tendon" ctrlrange="0 1.046666667" gainprm="25" biasprm="0 -25"/>
    <general name="r_thumb_oppose" class="hand" joint="r_hand_thumb_0_joint" ctrlrange="0 1.5708" gainprm="25" biasprm="0 -25"/>
    <general name="r_thumb_proximal" class="hand" joint="r_hand_thumb_1_joint" ctrlrange="0 1.5708" gainprm="20" biasprm="0 -20"/>
    <general name="r_thumb_distal" class="hand" tendon="r_thumb_distal_tendon" ctrlrange="0 2.965555556" gainprm="20" biasprm="0 -20"/>
    <general name="r_index_proximal" class="hand" joint="r_hand_index_1_joint" ctrlrange="0 1.5708" gainprm="20" biasprm="0 -20"/>
    <general name="r_index_distal" class="hand" tendon="r_index_distal_tendon" ctrlrange="0 2.965555556" gainprm="20" biasprm="0 -20"/>
    <general name="r_middle_proximal" class="hand" joint="r_hand_middle_1_joint" ctrlrange="0 1.5708" gainprm="20" biasprm="0 -20"/>
    <general name="r_middle_distal" class="hand" tendon="r_middle_distal_tendon" ctrlrange="0 2.965555556" gainprm="25" biasprm="0 -25"/>
    <general name="r_pinky" class="hand" tendon="r_pinky_tendon" ctrlrange="0 4.36" gainprm="25" biasprm="0 -25"/>
    <general name="torso_pitch" class="upper_body" joint="torso_pitch" ctrlrange="-0.38397 1.46608" gainprm="470" biasprm="0 -470"/>
    <general name="torso_roll" class="upper_body" joint="torso_roll" ctrlrange="-0.68068 0.68068" gainprm="990" biasprm="0 -990"/>
    <general name="torso_yaw" class="upper_body" joint="torso_yaw" ctrlrange="-1.02974 1.02974" gainprm="975" biasprm="0 -975"/>
    <general name="neck_pitch" class="upper_body" joint="neck_pitch" ctrlrange="-0.698 0.384" gainprm="195" biasprm="0 -195"/>
    <general name="neck_roll" class="upper_body" joint="neck_roll" ctrlrange="-0.349 0.349" gainprm="460" biasprm="0 -460"/>
    <general name="neck_yaw" class="upper_body" joint="neck_yaw" ctrlrange="-0.873 0.873" gainprm="195" biasprm="0 -195"/>
    <general name="r_shoulder_pitch" class="upper_body" joint="r_shoulder_pitch" ctrlrange="-1.66679 0.08727" gainprm="800" biasprm="0 -800"/>
    <general name="r_shoulder_roll" class="upper_body" joint="r_shoulder_roll" ctrlrange="0 2.80649" gainprm="200" biasprm="0 -200"/>
    <general name="r_shoulder_yaw" class="upper_body" joint="r_shoulder_yaw" ctrlrange="-0.64577 1.74533" gainprm="200" biasprm="0 -200"/>
    <general name="r_elbow" class="upper_body" joint="r_elbow" ctrlrange="0.09599 1.85005" gainprm="200" biasprm="0 -200"/>
    <general name="r_wrist_prosup" class="upper_body" joint="r_wrist_prosup" ctrlrange="-0.87266 0.87266" gainprm="195" biasprm="0 -195"/>
    <general name="r_wrist_pitch" class="upper_body" joint="r_wrist_pitch" ctrlrange="-1.13446 0.17453" gainprm="100" biasprm="0 -100"/>
    <general name="r_wrist_yaw" class="upper_body" joint="r_wrist_yaw" ctrlrange="-0.43633 0.43633" gainprm="105" biasprm="0 -105"/>
  </actuator>
</mujoco>
