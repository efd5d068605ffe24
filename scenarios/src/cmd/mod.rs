//! One module per subcommand.

pub mod run;
pub mod topology;
pub mod watch;
pub mod recognize;
pub mod train;
pub mod localize;
pub mod explore;
pub mod teach;
