//! Point clouds: streamed chunks in world coordinates, and cleaned clouds in a local frame.

use crate::geom::{Point3, Vector3};

/// A batch of scan points as read, in f64 world coordinates (struct of arrays, reused buffers).
#[derive(Debug, Clone, Default)]
pub struct PointChunk {
    /// Positions in the file's coordinate system.
    pub positions: Vec<Point3<f64>>,
    /// Per-point normals, when the file has them (same length as positions, or empty).
    pub normals: Vec<Vector3<f32>>,
    /// Per-point RGB colours, when the file has them (same length as positions, or empty).
    pub colors: Vec<[u8; 3]>,
}

impl PointChunk {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// True when the chunk has no points.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Empties the chunk, keeping its allocations.
    pub fn clear(&mut self) {
        self.positions.clear();
        self.normals.clear();
        self.colors.clear();
    }
}

/// A local frame: `world = local + origin`. Subtracting a georeferenced origin keeps
/// millimetres when data is later narrowed to f32.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LocalFrame {
    /// World coordinates of the local origin.
    pub origin: Vector3<f64>,
}

impl LocalFrame {
    /// World → local.
    pub fn to_local(&self, p: &Point3<f64>) -> Point3<f64> {
        p - self.origin
    }

    /// Local → world.
    pub fn to_world(&self, p: &Point3<f64>) -> Point3<f64> {
        p + self.origin
    }
}

/// A point cloud in a local frame (after reading and cleaning).
#[derive(Debug, Clone, Default)]
pub struct PointCloud {
    /// The frame the positions are in.
    pub frame: LocalFrame,
    /// Positions, local coordinates.
    pub positions: Vec<Point3<f64>>,
    /// Unit normals (same length as positions, or empty when not yet estimated).
    pub normals: Vec<Vector3<f64>>,
}

impl PointCloud {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// True when there are no points.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }
}
