//! trussclimb: single-step and whole-climb motion planning for biped climbing robots
//! (Climbot-5D/6D) in spatial trusses, verified in rapier physics.
//!
//! Data flows top to bottom: `world` → `robot` → `collision` → `plan` → `sim` → `record`.
//! The planner (`plan`, `collision`) never calls rapier and `sim` never calls the planner;
//! they meet only through the plan file (`planfile`), the world and the robot model.

pub mod collision;
pub mod plan;
pub mod planfile;
pub mod record;
pub mod report;
pub mod robot;
pub mod route;
pub mod sim;
pub mod trajectory;
pub mod world;
