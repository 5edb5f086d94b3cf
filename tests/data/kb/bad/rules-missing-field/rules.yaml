# The hard rules of every mission (the knowledge-base spec lists seven). Rules name roles.
- id: 1
  name: clearance-and-separation
  text: >-
    No UAV comes closer to a known obstacle than the clearance, and no two airborne UAVs come
    closer than the collision distance.
  applies_to: [inspector, searcher, relay]
  limits: [default_clearance, collision_distance, airframe_radius, tracking_margin]
  codes: [CRF-E301, CRF-E302]
- id: 2
  name: safe-altitude-over-unmapped
  text: >-
    No UAV flies below the safe transit altitude where the ground below it has not been mapped
    yet. The base area is known ground from the start, and where every obstacle is known before
    flight all ground counts as mapped.
  applies_to: [inspector, searcher, relay]
  limits: [safe_transit_altitude, base_area_radius]
  codes: [CRF-E304]
- id: 3
  name: relay-link
  text: >-
    Whenever an inspector or a searcher is airborne outside the base area, a relay is airborne
    and within the relay link distance of it (3-D distance).
  applies_to: [inspector, searcher]
  limits: [relay_link, base_area_radius]
  codes: [CRF-E401]
- id: 4
  name: relay-to-base
  text: The relay stays within the relay base distance of the base station (3-D distance).
  applies_to: [relay]
  limits: [relay_base]
  codes: [CRF-E401]
- id: 5
  text: No UAV enters an active wind zone.
  applies_to: [inspector, searcher, relay]
  limits: [tracking_margin]
  codes: [CRF-E307]
- id: 6
  name: geofence-and-ceiling
  text: Every UAV stays inside the operating area and under the ceiling.
  applies_to: [inspector, searcher, relay]
  limits: [tracking_margin]
  codes: [CRF-E305, CRF-E303]
- id: 7
  name: return-within-endurance
  text: Every UAV that takes off lands back on its pad within its usable endurance.
  applies_to: [inspector, searcher, relay]
  limits: [endurance, reserve, detour_allowance]
  codes: [CRF-E203, CRF-E205]
