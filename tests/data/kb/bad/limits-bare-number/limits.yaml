# The numbers the knowledge-base spec fixes. Units are part of every value.
cruise_speed: 9.5 m/s          # the 10 m/s limit leaves room for tracking overshoot
climb_rate: 3 m/s
descent_rate: 2 m/s
acceleration: 2 m/s^2          # horizontal
endurance: 60              # of flight per UAV
reserve: 10 %                  # of the endurance: 54 min usable
sensors:
  scene:                       # UAV1's mapping camera
    field_of_view: 90 deg      # footprint disc of radius = altitude * tan(fov / 2)
    maps: true
  infrared:                    # UAV2's thermal camera
    field_of_view: 90 deg
    detection_threshold: 0.5   # a survivor in the footprint with thermal >= this is detected
lane_overlap: 10 %             # of the footprint width: spacing 1.8 x altitude
airframe_radius: 0.5 m
tracking_margin: 3 m           # 3 m against fixed things, 6 m between two UAVs; never on coverage
collision_distance: 1 m        # 2 x airframe radius
default_clearance: 5 m         # from the airframe's edge
safe_transit_altitude: 60 m    # over unmapped ground
mapping_margin: 30 m           # a mapping scan maps its region grown by this much
detour_allowance: 3 min        # per UAV with provisional legs
base_area_radius: 50 m         # known ground around the base station
relay_link: 400 m              # rule 3
relay_base: 1000 m             # rule 4
