<?xml version="1.0" encoding="UTF-8"?>
<!--
  The access-control policy of a secured gimbal_fsmc graph, in SROS2's
  policy format (sros2 policy version 0.2.0). launch_scripts/keystore.sh
  makes a keystore from it; on a full ROS 2 install the same files come from
  `ros2 security generate_artifacts -k KEYSTORE -p params/policy.xml` (README
  "Security"). Each enclave is one process; names follow ROS 2 (absolute
  with /, private with ~, others relative to the profile's ns) and may use
  the DDS Security wildcards (* ? [...]).

  The nodes run in the root namespace here. Run them in another namespace,
  or under other node names, and the profile's ns and node must follow
  (the enclave path need not). Comments go inside an <enclave>: sros2
  takes every child of <enclaves> for an enclave, a comment too.
-->
<policy version="0.2.0">
  <enclaves>
    <enclave path="/gimbal_controller">
      <!-- The controller: reads the payload's sensors, the vehicle's inputs,
           setpoints and a joystick (joy, for manual control); writes the effort, its diagnostics and its own topics;
           answers its own services (enable, reset, parameters, lifecycle). -->
      <profiles>
        <profile ns="/" node="gimbal_controller">
          <topics subscribe="ALLOW">
            <topic>imu</topic>
            <topic>joint_states</topic>
            <topic>setpoint/*</topic>
            <topic>joy</topic>
            <topic>vehicle/*</topic>
            <topic>/clock</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics publish="ALLOW">
            <topic>effort</topic>
            <topic>effort_commands</topic>
            <topic>~/*</topic>
            <topic>/tf</topic>
            <topic>/diagnostics</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/*</service>
          </services>
        </profile>
      </profiles>
    </enclave>

    <enclave path="/gimbal_sim">
      <!-- The simulator: the reverse of the controller, plus its truth, the
           vehicle's inputs, /clock and its scripted rate command. -->
      <profiles>
        <profile ns="/" node="gimbal_sim">
          <topics subscribe="ALLOW">
            <topic>effort</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics publish="ALLOW">
            <topic>imu</topic>
            <topic>joint_states</topic>
            <topic>vehicle/*</topic>
            <topic>setpoint/rate</topic>
            <topic>~/*</topic>
            <topic>/clock</topic>
            <topic>/diagnostics</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/*</service>
          </services>
        </profile>
      </profiles>
    </enclave>

    <enclave path="/ground_station">
      <!-- A ground station: reads every topic and sends setpoints and a
           joystick's readings (joy), and may
           send the controller ~/point_at goals; it may not write the sensors
           or the effort, nor call the nodes' other services (enable, reset,
           parameters); it answers its own. -->
      <profiles>
        <profile ns="/" node="ground_station">
          <topics subscribe="ALLOW">
            <topic>/*</topic>
          </topics>
          <topics publish="ALLOW">
            <topic>setpoint/*</topic>
            <topic>joy</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <services request="ALLOW">
            <service>/gimbal_controller/point_at/_action/*</service>
          </services>
          <services reply="ALLOW">
            <service>~/*</service>
          </services>
        </profile>
      </profiles>
    </enclave>

    <enclave path="/gimbal_experiment">
      <!-- gimbal_experiment: runs the paper's experiment against the pair
           (reads every topic, calls the controller's and the simulator's
           services, sends setpoints). -->
      <profiles>
        <profile ns="/" node="gimbal_experiment">
          <topics subscribe="ALLOW">
            <topic>/*</topic>
          </topics>
          <topics publish="ALLOW">
            <topic>setpoint/*</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <services request="ALLOW">
            <service>/gimbal_controller/*</service>
            <service>/gimbal_sim/*</service>
          </services>
          <services reply="ALLOW">
            <service>~/*</service>
          </services>
        </profile>
      </profiles>
    </enclave>

    <enclave path="/gimbal_tune">
      <!-- gimbal_tune: identifies the plant and writes gains (calls the
           controller's and the simulator's services, reads every topic). -->
      <profiles>
        <profile ns="/" node="gimbal_tune">
          <topics subscribe="ALLOW">
            <topic>/*</topic>
          </topics>
          <topics publish="ALLOW">
            <topic>setpoint/*</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <services request="ALLOW">
            <service>/gimbal_controller/*</service>
            <service>/gimbal_sim/*</service>
          </services>
          <services reply="ALLOW">
            <service>~/*</service>
          </services>
        </profile>
      </profiles>
    </enclave>

    <enclave path="/gimbal_mavlink">
      <!-- gimbal_mavlink: the autopilot's gimbal device, or the gimbal
           manager. Reads the controller's attitude, the joints and the
           diagnostics (and, as the manager, the vehicle's odometry);
           writes attitude, rate and point setpoints and (as the device)
           the vehicle's odometry; sets the controller's parameters (yaw
           mode). -->
      <profiles>
        <profile ns="/" node="gimbal_mavlink">
          <topics subscribe="ALLOW">
            <topic>/gimbal_controller/*</topic>
            <topic>joint_states</topic>
            <topic>/diagnostics</topic>
            <topic>/parameter_events</topic>
            <topic>vehicle/odometry</topic>
          </topics>
          <topics publish="ALLOW">
            <topic>setpoint/attitude</topic>
            <topic>setpoint/rate</topic>
            <topic>setpoint/point</topic>
            <topic>vehicle/odometry</topic>
            <topic>~/*</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <services request="ALLOW">
            <service>/gimbal_controller/*</service>
          </services>
          <services reply="ALLOW">
            <service>~/*</service>
          </services>
        </profile>
      </profiles>
    </enclave>

    <enclave path="/gimbal_bench">
      <!-- gimbal_bench's sensor side (the cost of security, secured against
           unsecured): writes the payload's sensors as an IMU and a motor
           driver would, reads the effort. -->
      <profiles>
        <profile ns="/" node="gimbal_bench">
          <topics subscribe="ALLOW">
            <topic>effort</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics publish="ALLOW">
            <topic>imu</topic>
            <topic>joint_states</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/*</service>
          </services>
        </profile>
      </profiles>
    </enclave>
  </enclaves>
</policy>
