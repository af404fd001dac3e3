//! Zones: the exterior envelope and the rooms, from a zone model or derived from the design.
