//! Scan cleaning: voxel downsampling, statistical outlier removal, normals.
