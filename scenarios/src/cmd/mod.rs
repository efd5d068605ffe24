//! One module per subcommand.

pub mod topology;
pub mod watch;
pub mod teach;
