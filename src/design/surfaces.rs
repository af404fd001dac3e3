//! The visible skin of a design: each element's planar faces minus what other elements hide.
