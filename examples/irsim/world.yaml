# IR-SIM 2.x world: the project's environment (a) (configs/environments/a.toml),
# its walls as line strings, the robot a Nomad 200-like disc (radius 0.265 m)
# at a's start, with a full-circle 2-D lidar from which drive.py builds the
# 16-sonar ring the rule base was learned with.
world:
  height: 10
  width: 16
  offset: [-3, -3]
  step_time: 0.25        # the rule base's control period (rules.json: forward_model.control_period_s)
  sample_time: 0.25
  collision_mode: stop

robot:
  - kinematics: {name: diff}
    shape: {name: circle, radius: 0.265}
    state: [5.0, 4.8, 0.0]
    vel_min: [0.0, -3.0]
    vel_max: [0.61, 3.0]
    acce: [.inf, .inf]
    sensors:
      - name: lidar2d
        range_min: 0.0
        range_max: 7.0
        angle_range: 6.28    # a full circle: IR-SIM takes the angle modulo 2*pi, so 2*pi would be 0
        number: 1257         # about 0.29 deg apart (linspace over the range)
        noise: false

obstacle:
  - shape:
      name: linestring
      vertices: [[0.0, 0.0], [10.0, 0.0], [10.0, 4.0], [0.0, 4.0], [0.0, 0.0]]
    state: [0, 0, 0]         # IR-SIM's default state [1, 1, 0] would shift the vertices
  - shape:
      name: linestring
      vertices: [[-3.0, -3.0], [2.0, -3.0], [2.0, -1.3], [8.0, -1.3], [8.0, -3.0], [13.0, -3.0], [13.0, 7.0], [-3.0, 7.0], [-3.0, -3.0]]
    state: [0, 0, 0]
