//! Registration of the scan to the design: coarse alignment, then robust point-to-plane ICP.
