//! `myograsp hand`: a simulated hand that speaks the protocol on a serial port.

use clap::Args;

use crate::error::Result;
use crate::hand::link::serve;
use crate::hand::system::HandSetup;

/// Arguments of `myograsp hand`.
#[derive(Debug, Args)]
pub struct HandArgs {
    /// Serial device (a pseudo-terminal works: see docs/protocol.md).
    #[arg(long)]
    pub port: String,
    /// Baud rate.
    #[arg(long, default_value_t = 115_200)]
    pub baud: u32,
    /// Finger controller: `pid` or `fuzzy`.
    #[arg(long, value_enum, default_value = "pid")]
    pub controller: super::choices::ControllerArg,
    /// Object met by each grasp: `standard`, `none` or `<radius mm>,<stiffness N/m>`.
    #[arg(long, default_value = "standard")]
    pub object: String,
    /// A grasp library other than the built-in one.
    #[arg(long)]
    pub grasps: Option<std::path::PathBuf>,
}

/// Runs `myograsp hand` until the link is lost.
pub fn run(a: HandArgs) -> Result<()> {
    let setup = HandSetup::from_options(a.controller.into(), &a.object, a.grasps.as_deref())?;
    eprintln!(
        "myograsp hand: serving {} at {} baud ({:?} controller); `?` lists the commands",
        a.port, a.baud, setup.control.mode
    );
    let s = serve(&a.port, a.baud, setup, &mut |_| false)?;
    eprintln!(
        "{} commands accepted, {} refused, {:.1} s",
        s.accepted, s.refused, s.seconds
    );
    Ok(())
}
