# Operator intents and what grounding + the tactics planner must make of them (issue 16).
# Keys: t: the words; ask: a phrase the one question must contain (no program then);
# task, region (spatial context), uavs (tasked UAVs), sensors (scan/orbit sensors),
# no_map (no mapping scan), relay_alt (the relay's altitude), avoid (program lines),
# has (intent constraint kinds), priority, verify (also run the verifier: must be valid).
# --- the paper's example and its paraphrases
- {t: "immediately send two drones to the collapsed red-roofed building in area B to check for life signals, and have another drone provide a high-altitude communication relay", task: inspect, uavs: [UAV1, UAV2, UAV3], sensors: [scene, infrared], no_map: true, relay_alt: 115, priority: high, has: [team, direct, relay_altitude], verify: true}
- {t: "Right away, send a pair of drones to the red roofed building in sector B to look for signs of life; a third drone keeps a high altitude relay", task: inspect, uavs: [UAV1, UAV2, UAV3], sensors: [scene, infrared], no_map: true, relay_alt: 115}
- {t: "Immediately get two UAVs over the collapsed building with the red roof and check for body heat, another drone relays comms from high up", task: inspect, sensors: [scene, infrared], relay_alt: 115, no_map: true}
- {t: "send two drones to the collapsed red house to check for heat signatures, and a high-altitude relay", task: inspect, sensors: [scene, infrared], relay_alt: 115, verify: true}
- {t: "two drones to the red-roofed building, check for life signals, the third one provides a relay", task: inspect, uavs: [UAV1, UAV2, UAV3], sensors: [scene, infrared]}
- {t: "urgent: a pair of drones to the collapsed building in area B, thermal check for survivors, keep a relay link", task: inspect, sensors: [scene, infrared], priority: high}
- {t: "immediately send two drones to the collapsed red-roofed building in area D to check for life signals", ask: "not in sector D"}
- {t: "send two drones to check the red-roofed building for life signals", task: inspect, sensors: [scene, infrared], uavs: [UAV1, UAV2, UAV3]}
- {t: "send both drones to inspect the water tower, another one relays at high altitude", task: inspect, sensors: [scene, infrared], relay_alt: 115, verify: true}
- {t: "I need two drones on the school building, one with the camera one with infrared", task: inspect, sensors: [scene, infrared]}
# --- the unified mission (map then search) and its paraphrases
- {t: "Map the disaster zone, then search it for survivors with thermal imaging, and keep a relay link to the base.", task: map_and_search, region: zone, sensors: [scene, infrared], uavs: [UAV1, UAV2, UAV3], verify: true}
- {t: "survey the whole zone and then look for victims using infrared, keep comms to base", task: map_and_search, region: zone, sensors: [scene, infrared]}
- {t: "map everything first, then search for people with heat sensors", task: map_and_search, has: [schedule]}
- {t: "chart the zone then hunt for survivors with thermal", task: map_and_search, sensors: [scene, infrared]}
- {t: "map the zone and find anyone trapped, use IR", task: map_and_search, has: [use_thermal_imaging]}
- {t: "Map the disaster area and search it for survivors, use all of them", task: map_and_search, uavs: [UAV1, UAV2, UAV3]}
- {t: "map the zone then search it with thermal, pipelined sector by sector", task: map_and_search}
- {t: "recon the zone then look for casualties with FLIR", task: map_and_search, has: [use_thermal_imaging]}
# --- mapping (the camera) and exclusions
- {t: "just map sector B, nothing else", task: map, region: sector B, sensors: [scene], uavs: [UAV1, UAV3]}
- {t: "map the zone only, no search", task: map, region: zone, sensors: [scene]}
- {t: "only map it, no need to search", task: map, sensors: [scene]}
- {t: "survey sector C", task: map, region: sector C, sensors: [scene]}
- {t: "map the north-east quadrant", task: map, region: sector A}
- {t: "map the south west sector", task: map, region: sector C}
- {t: "photograph the water tower", task: inspect, sensors: [scene], uavs: [UAV1, UAV3]}
- {t: "assess damage to the school building", task: inspect, sensors: [scene]}
- {t: "take pictures of the hospital", task: inspect, sensors: [scene]}
- {t: "get imagery of the collapsed building", task: inspect, sensors: [scene]}
- {t: "map sector D with a spiral pattern", task: map, region: sector D}
- {t: "map sector A, then nothing else", task: map, region: sector A}
- {t: "map the zone, keep UAV1 below 90 m", task: map, has: [altitude]}
- {t: "two drones to map sector B", ask: "mapping camera"}
- {t: "map around the water tower", task: map, region: "(620, 560)"}
- {t: "survey within 200 m of the hospital", task: map, region: "circle (660, 280) radius 200 m"}
# --- searches (infrared), sectors and places
- {t: "search area B for survivors", task: search, region: sector B, sensors: [scene, infrared]}
- {t: "search sector C with thermal", task: search, region: sector C, sensors: [scene, infrared]}
- {t: "look for heat signatures in sector D", task: search, region: sector D, has: [use_thermal_imaging]}
- {t: "search the north-west quadrant for survivors", task: search, region: sector B}
- {t: "search the south east quadrant", task: search, region: sector D}
- {t: "search the NE quadrant for victims", task: search, region: sector A}
- {t: "find survivors in the northeastern sector", task: search, region: sector A}
- {t: "look for people in the south-western quadrant", task: search, region: sector C}
- {t: "search sector A for body heat", task: search, region: sector A, has: [use_thermal_imaging]}
- {t: "find anyone alive in area C", task: search, region: sector C, has: [use_thermal_imaging]}
- {t: "search near the water tower for survivors", task: search, region: "(620, 560)", sensors: [scene, infrared]}
- {t: "look for survivors around the hospital", task: search, region: "(660, 280)"}
- {t: "search within 200 m of the school building for victims", task: search, region: "circle (330, 300) radius 200 m"}
- {t: "search within 150 m of the water tower with IR", task: search, region: "circle (620, 560) radius 150 m"}
- {t: "find people close to the collapsed building", task: search, region: "(330, 560)"}
- {t: "search for survivors next to the red roofed house", task: search, region: "(330, 560)"}
- {t: "search around (500, 500) for survivors with infrared", task: search, region: "(500, 500)"}
- {t: "search the zone for survivors with thermal", task: search, region: zone, sensors: [scene, infrared]}
- {t: "sweep the whole zone for heat signatures", task: search, region: zone}
- {t: "search sector B with a perimeter sweep", task: search, region: sector B}
- {t: "search sector C, lawnmower pattern", task: search, region: sector C}
- {t: "search sector D for survivors, scan at 25 m", task: search, has: [scan_altitude]}
- {t: "search sector B within 30 minutes", task: search, has: [deadline]}
- {t: "search sector F", ask: "no 'sector F'"}
- {t: "search the north part of the zone", ask: "two sectors"}
- {t: "one drone to search sector B", ask: "two drones"}
- {t: "three drones searching sector A with thermal", ask: "field UAVs"}
- {t: "send four drones to search the zone", ask: "field UAVs"}
- {t: "send two drones to search sector B with infrared", task: search, region: sector B, uavs: [UAV1, UAV2, UAV3]}
# --- urgency at a landmark: straight there, no mapping first
- {t: "immediately search the water tower for survivors", task: inspect, sensors: [infrared], no_map: true, has: [direct], verify: true}
- {t: "right away check the hospital for life signals", task: inspect, sensors: [infrared], no_map: true, priority: high}
- {t: "urgently look for heat signatures at the school building", task: inspect, sensors: [infrared], no_map: true}
- {t: "as soon as possible, find survivors at the red roofed building", task: inspect, no_map: true}
- {t: "emergency: check the collapsed building for survivors with thermal", task: inspect, sensors: [infrared]}
- {t: "at once, inspect the water tower with infrared", task: inspect, sensors: [infrared], has: [direct]}
- {t: "immediately search sector B for survivors", task: search, region: sector B, priority: high}
# --- inspections (the orbit tactic) and references
- {t: "Inspect the red-roofed building", task: inspect, region: 'object "collapsed building, red roof"', sensors: [scene]}
- {t: "orbit the water tower three times", task: inspect, sensors: [scene]}
- {t: "inspect the water tank with thermal", task: inspect, sensors: [infrared]}
- {t: "examine the blue-roofed school", task: inspect, region: 'object "school building, blue roof"'}
- {t: "circle around the clinic", task: inspect, region: 'object "hospital"'}
- {t: "investigate the collapsed structure", task: inspect, region: 'object "collapsed building, red roof"'}
- {t: "take a look at the hospital", task: inspect}
- {t: "check the water tower, keep UAV3 above 80 m", task: inspect, has: [altitude]}
- {t: "inspect the building", ask: "which one"}
- {t: "inspect the old bridge", ask: "known objects"}
- {t: "inspect the stadium", ask: "known objects"}
- {t: "orbit the area I marked", ask: "none came with the request"}
- {t: "three drones to inspect the water tower", ask: "field UAVs"}
- {t: "send a drone to inspect the school building", task: inspect, uavs: [UAV1, UAV3]}
- {t: "inspect the hospital with a fixed relay", task: inspect}
# --- keep-outs and margins
- {t: "search the zone for survivors, keep at least 80 m from the hospital", task: search, avoid: ['avoid object "hospital" margin 80 m']}
- {t: "map the zone but stay 50 m away from the water tower", task: map, avoid: ['avoid object "water tower" margin 50 m']}
- {t: "search sector D, no closer than 60 m to the hospital", avoid: ['avoid object "hospital" margin 60 m']}
- {t: "map the zone, keep a 100 m buffer around the school building", avoid: ['avoid object "school building, blue roof" margin 100 m']}
- {t: "search the zone with thermal, avoid the north-west quadrant", task: search, avoid: ["avoid sector B"]}
- {t: "map the zone and avoid sector C", task: map, avoid: ["avoid sector C"]}
- {t: "map the zone, steer clear of the water tower by 40 m", avoid: ['avoid object "water tower" margin 40 m']}
- {t: "search the zone but keep away from the hospital", avoid: ['avoid object "hospital" margin 20 m']}
- {t: "map the zone, stay out of the wind", has: [avoid]}
- {t: "search the zone, keep at least 80 m from the stadium", ask: "known objects"}
- {t: "search the zone, keep clearance of 15 m", has: [clearance]}
- {t: "map the zone, keep UAV1 above 300 ft", ask: "metres"}
# --- relay words
- {t: "map sector A with a high-altitude relay", task: map, relay_alt: 115}
- {t: "search sector C, the relay as high as possible", task: search, relay_alt: 115}
- {t: "inspect the water tower and keep comms to the base", task: inspect, has: [keep_relay_link]}
- {t: "keep a relay station at (300, 200)", ask: "A relay serves the UAVs"}
- {t: "provide a communication relay", ask: "A relay serves the UAVs"}
# --- unclear or beyond the fleet
- {t: "please do something", ask: "could not tell the task"}
- {t: "send a drone to the water tower", ask: "could not tell the task"}
- {t: "go", ask: "could not tell the task"}
- {t: "", ask: "What should the swarm do"}
