# The fleet (the paper's Table 3). Units are part of every value.
UAV1:
  role: inspector
  max_speed: 10 m/s
  payload: [scene]
  duty: global mapping of the zone, gives obstacle data to the swarm
  duty_band: [50 m, 100 m]
UAV2:
  role: searcher
  max_speed: 10 m/s
  payload: [infrared]
  duty: low-altitude search for survivor heat signatures
  duty_band: [10 m, 30 m]
UAV3:
  role: pilot
  max_speed: 10 m/s
  payload: [comms]
  duty: keeps the link between the agents and the base
  duty_band: [30 m, 120 m]
