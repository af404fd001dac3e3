//! plumb checks an as-built building scan against its as-designed model: it registers the scan,
//! finds every design surface in it, measures how far each was built from its design dimensions
//! and judges the deviations against building tolerances.
//!
//! The stages are modules, in the order data flows through them; [`check`] runs them all:
//!
//! | stage | module | what it does |
//! |---|---|---|
//! | read | [`read`], [`ifc`] | streams scans (LAS/LAZ, PLY, E57, XYZ, OBJ) in chunks; parses designs |
//! | clean | [`clean`] | voxel downsampling, statistical outlier removal, normals |
//! | repair | [`repair`] | drops degenerate faces, welds duplicate vertices |
//! | design | [`design`] | elements, visible surfaces, zones |
//! | register | [`register`] | coarse pose search, point-to-plane ICP, pose choice |
//! | segment | [`segment`] | coplanar regions of the scan (and of meshes) |
//! | locate | [`locate`] | where each element was built, when it moved |
//! | match | [`matching`] | scan regions to design surfaces |
//! | measure | [`measure`] | built side lengths, plane offset, coverage, per-point deviation |
//! | judge | [`judge`] | tolerances, flatness, per-surface status, the evidence verdict |
//! | report | [`report`], [`mod@write`] | writes report.json, CSV, HTML, PLY heat maps, BCF |
//!
//! Shared by the stages: [`geom`] (planes, frames, polygons, robust statistics), [`spatial`]
//! (cell grids, k-d tree, occupancy, box tree), [`cloud`] and [`mesh`] (the data), [`progress`]
//! and [`error`].
#![forbid(unsafe_code)]
#![warn(missing_docs)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod check;
pub mod clean;
pub mod cloud;
pub mod design;
pub mod error;
pub mod fit;
pub mod geom;
pub mod ifc;
pub mod judge;
pub mod locate;
pub mod matching;
pub mod measure;
pub mod mesh;
pub mod progress;
pub mod read;
pub mod register;
pub mod repair;
pub mod report;
pub mod segment;
pub mod spatial;
pub mod write;

pub use error::{Error, Result};
