//! The planner's collision model (paper, "Collision detection"), one query per module:
//! segment–segment distance (`segment`), the workspace-sphere pole filter (eq. 12,
//! `sphere_clip`), the checker of one step (Algorithm 1, `checker`), self pairs proven clear
//! once per robot (`structural`), a checker that reuses the last clearances (`coherent`), the
//! state validity checker with its counters and cache (`validity`), and conservative
//! advancement along a joint polyline (`advance`), the grasp candidates along the poles
//! that the open gripper can take (`grips`), and a hash grid of what lies near a point (`grid`).
pub mod advance;
pub mod checker;
pub mod coherent;
pub mod grid;
pub mod grips;
pub mod segment;
pub mod sphere_clip;
pub mod structural;
pub mod validity;

pub use checker::{Checker, DEFAULT_MARGIN, Hit};
pub use coherent::{CoherentChecker, DEFAULT_HEADROOM};
