//! Segmentation into planar regions: meshes by connectivity, point clouds by region growing.

pub mod cloud;
pub mod mesh;

pub use mesh::{
    coplanar_regions, coplanar_regions_by_group, region_surfaces, region_surfaces_with,
    segment_mesh, MeshRegion, SegmentOptions, SegmentStats,
};
