# Worked examples for in-context learning (Algorithm 1, FindMostSimilarExemplar).
- id: unified-sar
  intent: >-
    Map the disaster zone, then search it for survivors with thermal imaging, keeping every
    UAV linked to the base.
  task_type: unified
  keywords: [map, search, survivors, thermal, zone, relay]
  reasoning:
    analyze: >-
      Two duties over the whole zone: mapping (needs the scene camera, UAV1) and search (needs
      infrared, UAV2). Unmapped ground is only safe at 60 m or more, so the low search follows
      the mapping. The zone is more than 600 m out, so both need a relay within 400 m.
    retrieve: >-
      wide-area-lawnmower-mapping for UAV1, wide-area-lawnmower-search for UAV2, moving-relay
      for UAV3 (the two field UAVs range too far apart for one station).
    assign: UAV1 inspector maps at 100 m; UAV2 searcher sweeps at 30 m; UAV3 relay at 110 m.
    sequence: >-
      Mapping first; search after mapping is done; the relay flies from the start and serves
      both; every UAV returns to its pad inside the 60 min deadline.
  program: unified-sar.crf
  scene: {seed: 7}
- id: search-avoid-sector
  intent: >-
    Map sector D and search it for survivors with thermal imaging, but keep out of the
    north-west quadrant.
  task_type: search
  keywords: [search, avoid, sector, quadrant, north-west, survivors, thermal]
  reasoning:
    analyze: >-
      The work is sector D (SE); the operator excludes sector B (NW), so every route and the
      relay's track go around it. The searcher may fly low only over mapped ground.
    retrieve: >-
      wide-area-lawnmower-mapping and wide-area-lawnmower-search over sector D, moving-relay.
    assign: UAV1 maps sector D at 100 m; UAV2 searches it at 30 m; UAV3 relays for both at 110 m.
    sequence: >-
      Searching starts when mapping is done; the relay serves both and lands last.
  program: search-avoid-sector.crf
  scene: {seed: 11}
- id: building-inspection
  intent: >-
    Check the grey-roofed apartment block for people trapped inside: look at it closely from
    all sides, with the thermal camera too.
  task_type: inspection
  keywords: [inspect, building, apartment, orbit, thermal, close, landmark, trapped]
  reasoning:
    analyze: >-
      One known landmark, "apartment block, grey roof" (31 m tall), 790 m north of the base. The
      ground around it is unmapped, so the searcher may only go low where the inspector's orbit
      has mapped; the landmark is more than 400 m out, so a relay is needed.
    retrieve: >-
      building-orbit-inspection for UAV1 (mapping orbit above the roof) and UAV2 (thermal orbit
      at 30 m), moving-relay for UAV3 (it follows each orbiting UAV, from take-off to landing).
    assign: >-
      UAV1 orbits at 60 m with the scene camera (footprint radius 60 m maps the ring around the
      building); UAV2 orbits at 30 m with infrared; UAV3 relays for both at 110 m.
    sequence: >-
      The thermal orbit waits for the mapping orbit; the relay flies from the start until both
      have landed; deadline 30 min.
  program: building-inspection.crf
  scene: {seed: 3}
