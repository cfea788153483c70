//! The hand side: the [`sim`]ulated hand (the plant), the ASCII command [`protocol`], the
//! [`system`] that puts planner, master and plant behind that protocol, and the serial
//! [`link`] (`myograsp hand --port`, and the stream's `--hand serial:`).

pub mod grasp_report;
pub mod link;
pub mod protocol;
pub mod sim;
pub mod system;
