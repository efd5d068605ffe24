//! One module per subcommand.

pub mod buttons;
pub mod calibrate;
pub mod explore;
pub mod grasp;
pub mod localize;
pub mod recognize;
pub mod run;
pub mod serve_robot;
pub mod teach;
pub mod teach_poses;
pub mod topology;
pub mod train;
pub mod watch;
