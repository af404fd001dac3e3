//! Scan poses: where the scanner's coordinate system sits relative to the design frame.

use plumb::geom::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// A scan pose. Scan coordinates are `design_to_scan() · p` for a design-frame point `p`:
/// first a yaw about Z, then a tilt about a horizontal axis at `tilt_axis_deg` from X, then the
/// translation (so a georeferenced pose has scan coordinates near `translation`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Rotation about Z, degrees.
    pub yaw_deg: f64,
    /// Tilt angle, degrees.
    pub tilt_deg: f64,
    /// Azimuth of the horizontal tilt axis from X, degrees.
    pub tilt_axis_deg: f64,
    /// Translation of the design origin in scan coordinates, m.
    pub translation: Vector3<f64>,
}

impl Pose {
    /// The identity pose: scan frame = design frame.
    pub fn identity() -> Pose {
        Pose {
            yaw_deg: 0.0,
            tilt_deg: 0.0,
            tilt_axis_deg: 0.0,
            translation: Vector3::zeros(),
        }
    }

    /// A level pose turned by `yaw_deg` and shifted by a few metres.
    pub fn yaw(yaw_deg: f64) -> Pose {
        Pose {
            yaw_deg,
            tilt_deg: 0.0,
            tilt_axis_deg: 0.0,
            translation: Vector3::new(3.2, -2.7, 0.45),
        }
    }

    /// An arbitrary pose: yaw 37.4°, tilt 0.8° about an axis at 25°, shift (−4.1, 6.3, 1.2).
    pub fn random() -> Pose {
        Pose {
            yaw_deg: 37.4,
            tilt_deg: 0.8,
            tilt_axis_deg: 25.0,
            translation: Vector3::new(-4.1, 6.3, 1.2),
        }
    }

    /// A georeferenced pose (UTM-like): yaw 112.3°, tilt 0.3°, shift (512 345.6, 5 401 234.5, 123.4).
    pub fn georeferenced() -> Pose {
        Pose {
            yaw_deg: 112.3,
            tilt_deg: 0.3,
            tilt_axis_deg: 140.0,
            translation: Vector3::new(512_345.6, 5_401_234.5, 123.4),
        }
    }

    /// The standard poses used by tests and benches, with names.
    pub fn standard() -> Vec<(&'static str, Pose)> {
        vec![
            ("yaw0", Pose::yaw(0.0)),
            ("yaw90", Pose::yaw(90.0)),
            ("yaw180", Pose::yaw(180.0)),
            ("yaw270", Pose::yaw(270.0)),
            ("random", Pose::random()),
            ("georef", Pose::georeferenced()),
        ]
    }

    /// Design frame → scan frame.
    pub fn design_to_scan(&self) -> Isometry3<f64> {
        let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.yaw_deg.to_radians());
        let a = self.tilt_axis_deg.to_radians();
        let axis = nalgebra::Unit::new_normalize(Vector3::new(a.cos(), a.sin(), 0.0));
        let tilt = UnitQuaternion::from_axis_angle(&axis, self.tilt_deg.to_radians());
        Isometry3::from_parts(Translation3::from(self.translation), tilt * yaw)
    }

    /// Scan frame → design frame (what registration must recover).
    pub fn scan_to_design(&self) -> Isometry3<f64> {
        self.design_to_scan().inverse()
    }
}
