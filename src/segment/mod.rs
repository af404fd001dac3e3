//! Segmentation into planar regions: meshes by connectivity, point clouds by region growing.

pub mod cloud;
pub mod mesh;
