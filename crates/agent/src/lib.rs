//! PLACEHOLDER (agent owner).
