# Named, reusable ways to do a duty. Planners retrieve them by keywords and task type.
# `template` is a mission-language fragment; {NAME} slots are filled from `parameters` and
# the assignment ({UAV}, {REGION}, {TASK}, {SERVED}).
- name: wide-area-lawnmower-search
  duty: search
  roles: [searcher]
  task_types: [search, coverage]
  keywords: [search, survivors, thermal, infrared, coverage, sweep, find, victims, zone]
  when: >-
    Search a wide area for survivors with even coverage: parallel lanes (a Z-shaped pattern)
    spaced by the footprint width less the overlap. The default for a zone or sector search.
  parameters:
    altitude: {default: 30 m, text: "searcher duty band 10-30 m; low over mapped ground only"}
    spacing: {default: 54 m, text: "1.8 x altitude (footprint width less 10 % overlap)"}
  template: |-
    takeoff 60 m
    scan {REGION} with infrared pattern lawnmower altitude {altitude}
- name: wide-area-lawnmower-mapping
  duty: mapping
  roles: [inspector]
  task_types: [mapping, survey, coverage]
  keywords: [map, mapping, survey, obstacles, scene, global, overview, zone]
  when: >-
    Map a wide area high and fast so that lower flights can follow over known ground: lanes at
    the top of the inspector's band, with the mapping margin around the region.
  parameters:
    altitude: {default: 100 m, text: "inspector duty band 50-100 m"}
  template: |-
    takeoff {altitude}
    scan {REGION} with scene pattern lawnmower altitude {altitude}
- name: perimeter-sweep
  duty: search
  roles: [searcher, inspector]
  task_types: [search, inspection, patrol]
  keywords: [perimeter, boundary, edge, border, outline, fence, around]
  when: >-
    Check the boundary of a region (a collapse line, the edge of a flooded area) in one loop,
    inset by half the footprint, before or instead of a full sweep.
  parameters:
    altitude: {default: 30 m, text: "the role's duty band"}
  template: |-
    scan {REGION} with {SENSOR} pattern perimeter altitude {altitude}
- name: spiral-search
  duty: search
  roles: [searcher]
  task_types: [search]
  keywords: [spiral, last known position, centre, center, converge, focused, point]
  when: >-
    Search around a last known position or a compact region, rings from the boundary inwards,
    so that the most likely ground (the centre) is reached with the region already bounded.
  parameters:
    altitude: {default: 30 m, text: "searcher duty band"}
    spacing: {default: 54 m, text: "ring spacing, 1.8 x altitude"}
  template: |-
    scan {REGION} with infrared pattern spiral altitude {altitude} spacing {spacing}
- name: building-orbit-inspection
  duty: inspection
  roles: [inspector, searcher]
  task_types: [inspection, search]
  keywords: [building, inspect, orbit, circle, collapsed, structure, tower, landmark, object]
  when: >-
    Inspect one known structure closely: orbit it at a radius that keeps the clearance from its
    footprint, at an altitude above its top when it has not been mapped around.
  parameters:
    radius: {default: 40 m, text: "the object's half size plus clearance and margins"}
    altitude: {default: 60 m, text: "above the structure, inside the role's band"}
    laps: {default: 2, text: "full circles"}
  template: |-
    orbit object "{LABEL}" radius {radius} altitude {altitude} laps {laps} with {SENSOR}
- name: fixed-relay-station
  duty: relay
  roles: [pilot]
  task_types: [relay, communication]
  keywords: [relay, station, link, communication, fixed, hover, hub]
  when: >-
    The served UAVs work within 400 m of one point that is itself within 1000 m of the base:
    hover there high enough to clear every obstacle; simplest to verify.
  parameters:
    altitude: {default: 110 m, text: "relay duty band 30-120 m, above the obstacles"}
  template: |-
    takeoff {altitude}
    station {POINT} altitude {altitude}
    return
- name: moving-relay
  duty: relay
  roles: [relay]
  task_types: [relay, communication]
  keywords: [relay, follow, moving, link, communication, track, keep in range, both]
  when: >-
    The served UAVs range farther apart than a fixed station can cover: let the compiler
    synthesise a track that keeps every served UAV and the base within their link limits.
  parameters:
    altitude: {default: 110 m, text: "relay duty band 30-120 m"}
  template: |-
    takeoff {altitude}
    relay {SERVED} altitude {altitude}
    return
- name: pipelined-map-and-search
  duty: combined
  roles: [inspector, searcher, relay]
  task_types: [mapping, search, unified]
  keywords: [map, search, sector, pipeline, pipelined, faster, both, unified, follow, time]
  when: >-
    Mapping and search of the same zone with little time: the inspector maps sector by sector
    and the searcher sweeps each sector once it is mapped (after the mapping task has covered
    it), while one relay serves both. Cuts mission time against map-then-search.
  parameters:
    mapping_altitude: {default: 100 m, text: "inspector band"}
    search_altitude: {default: 30 m, text: "searcher band"}
    relay_altitude: {default: 110 m, text: "relay band"}
  template: |-
    task mapping_{SECTOR} by {INSPECTOR} {AFTER_MAPPING} {
      scan sector {SECTOR} with scene pattern lawnmower altitude {mapping_altitude}
    }
    task searching_{SECTOR} by {SEARCHER} after mapping_{SECTOR}.done {
      scan sector {SECTOR} with infrared pattern lawnmower altitude {search_altitude}
    }
