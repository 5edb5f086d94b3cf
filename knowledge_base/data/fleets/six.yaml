# The `six` fleet (spec/knowledge-base.md, Fleet), chosen with `--fleet six`:
# inspectors UAV1, UAV4; searchers UAV2, UAV5; relays UAV3, UAV6.
# The paper's three roles with its numbers per UAV (as in ../fleet.yaml), more ids.
# Units are part of every value.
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
  role: relay
  max_speed: 10 m/s
  payload: [comms]
  duty: keeps the link between the agents and the base
  duty_band: [30 m, 120 m]
UAV4:
  role: inspector
  max_speed: 10 m/s
  payload: [scene]
  duty: global mapping of the zone, gives obstacle data to the swarm
  duty_band: [50 m, 100 m]
UAV5:
  role: searcher
  max_speed: 10 m/s
  payload: [infrared]
  duty: low-altitude search for survivor heat signatures
  duty_band: [10 m, 30 m]
UAV6:
  role: relay
  max_speed: 10 m/s
  payload: [comms]
  duty: keeps the link between the agents and the base
  duty_band: [30 m, 120 m]
