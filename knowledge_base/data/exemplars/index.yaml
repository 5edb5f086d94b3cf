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
    Search the zone for survivors but avoid the north-west quadrant; start searching as soon
    as the first part is mapped.
  task_type: search
  keywords: [search, avoid, sector, quadrant, north-west, pipelined, survivors]
  reasoning:
    analyze: >-
      The operator excludes sector B (NW). The flyable part of the zone is sectors A, C and D;
      the searcher may fly low only over mapped ground.
    retrieve: >-
      pipelined-map-and-search (search follows mapping sector by sector), moving-relay.
    assign: UAV1 maps sectors A, D, then C at 100 m; UAV2 searches them at 30 m; UAV3 relays.
    sequence: >-
      Searching of A starts once mapping has covered 95 % of A; D and C after mapping is done; the
      relay serves both and lands last.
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
      at 30 m), fixed-relay-station for UAV3 (both orbits lie within 400 m of one point).
    assign: >-
      UAV1 orbits at 60 m with the scene camera (footprint radius 60 m maps the ring around the
      building); UAV2 orbits at 30 m with infrared; UAV3 hovers at (20, 450) at 110 m.
    sequence: >-
      The thermal orbit waits for the mapping orbit; the relay hovers from the start until both
      have landed; deadline 30 min.
  program: building-inspection.crf
  scene: {seed: 3}
