# Scene profiles of the simulated bin-picking robot (thesis §6.1: the
# "uncluttered" and "cluttered" difficulty regimes). Every key, its unit, its
# default (what an absent key means) and where the value comes from:
# docs/simulator.md. Loaded by app/sim/scene_profile.cpp; vap-sim-robot
# _profile:=NAME and vap-study use them.
format: vap-scene-profiles/1
profiles:
  - name: uncluttered
    description: separated objects on the table (thesis §6.1, figure 6.1)
    scene:
      cluttered: false
      min_objects: 4
      max_objects: 6
      margin_m: 0.02
      margin_px: 12
      object_similarity: 0.0
    lighting:
      shadows: true
      light_falloff: 0.35
      light_x_m: 0.35
      light_y_m: 0.30
    noise:
      color_sigma: 3.0
      depth_sigma_mm_at_1m: 4.0
      depth_hole_count: 12
      depth_hole_max_radius_px: 4
    camera_mount:
      offset_m: 0.20
      xy_error_sd_m: 0.003
      roll_error_sd_deg: 1.0
    actuation:
      command_latency_s: 0.05
      velocity_lag_s: 0.08
    grasp:
      centre_tolerance_m: 0.015
      angle_tolerance_deg: 10
      height_tolerance_m: 0.01
      slip_base_probability: 0.02
      slip_centre_50_m: 0.012
      slip_angle_50_deg: 10
      slip_height_50_m: 0.010
      slip_window_m: 0.02

  - name: cluttered
    description: touching, stacked and look-alike objects with flat clutter (thesis §6.1)
    scene:
      cluttered: true
      clutter_min_objects: 6
      clutter_max_objects: 9
      clutter_min_distractors: 1
      clutter_max_distractors: 3
      clutter_max_levels: 2     # an object may lie on one on the table, no towers
      clutter_new_heap_probability: 0.5   # half the objects start a heap of their own
      object_similarity: 0.3
    lighting:
      shadows: true
      light_falloff: 0.45
      light_x_m: 0.35
      light_y_m: 0.30
    noise:
      color_sigma: 4.0
      depth_sigma_mm_at_1m: 5.0
      depth_hole_count: 20
      depth_hole_max_radius_px: 5
    camera_mount:
      offset_m: 0.20
      xy_error_sd_m: 0.003
      roll_error_sd_deg: 1.0
    actuation:
      command_latency_s: 0.05
      velocity_lag_s: 0.08
    grasp:
      centre_tolerance_m: 0.015
      angle_tolerance_deg: 10
      height_tolerance_m: 0.01
      slip_base_probability: 0.02
      slip_centre_50_m: 0.012
      slip_angle_50_deg: 10
      slip_height_50_m: 0.010
      slip_window_m: 0.02

  - name: ideal
    description: SimConfig's defaults, no noise (the unit tests' world; a baseline)
    noise:
      color_sigma: 0
      depth_sigma_mm_at_1m: 0
      depth_hole_count: 0
      depth_hole_max_radius_px: 0
