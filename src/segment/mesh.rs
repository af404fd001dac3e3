//! Coplanar region segmentation of meshes.
