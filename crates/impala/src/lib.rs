//! PLACEHOLDER (impala owner).
