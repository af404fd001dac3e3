//! plumb checks an as-built building scan against its as-designed model: it registers the scan,
//! finds every design surface in it, measures how far each was built from its design dimensions
//! and judges the deviations against building tolerances.
//!
//! The stages are modules, in the order data flows through them: [`read`], [`clean`],
//! [`repair`], [`design`], [`register`], [`segment`], and the report writers.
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
