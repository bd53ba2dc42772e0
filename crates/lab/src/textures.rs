//! PLACEHOLDER (renderer owner).
