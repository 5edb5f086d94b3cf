"""Exact geometry the verifier shares: closed-form segment and solid distances, grown regions
(keep-outs, wind discs), the mapped-ground raster and sensor coverage.

Modules: `exact` (quadratic minima and windows, segment-solid distances), `solids` (planar
footprints of solids for routing), `keepout`, `raster` (`MappedRaster`), `coverage`."""
