//! The rig's workspace geometry, one copy that the simulator, the vision and the console's map
//! all use: the board in the robot frame, its squares, edges and corner order (`board.rs`,
//! `corners.rs`), where the camera rides on the arm (`mount.rs`) and its lens (`lens.rs`).
//! The simulator is the oracle the vision is tested against: one geometry keeps a bug from
//! hiding in two copies that agree.

mod board;
mod corners;
mod lens;
mod mount;

pub use board::BoardGeometry;
pub use corners::Feature;
pub use lens::Lens;
pub use mount::CameraMount;
