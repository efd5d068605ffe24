//! `hexskin recover IN.mcap --out OUT.mcap`: a recording cut off by a crash (`OUT.partial.mcap`
//! after kill -9 or a power loss) rewritten as a complete MCAP with every message up to the last
//! one that can be read (`adapters::record::recover`).

use std::path::PathBuf;

use serde_json::json;

use crate::{CliError, Common, Output};

#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The recording to read (complete or cut off).
    #[arg(value_name = "IN.mcap")]
    pub input: PathBuf,
    /// Where to write the complete recording (atomically; must differ from the input).
    #[arg(long, value_name = "OUT.mcap")]
    pub out: PathBuf,
}

pub fn run(args: &Args, _common: &Common) -> Result<Output, CliError> {
    if args.out == args.input {
        return Err(CliError::input(format!(
            "--out {}: the input itself; write the recovered file elsewhere",
            args.out.display()
        )));
    }
    let r = adapters::record::recover(&args.input, &args.out)?;
    let human = format!(
        "{}: {} messages on {} channels{} → {}\n",
        args.input.display(),
        r.messages,
        r.channels,
        match &r.cut_off {
            Some(e) => format!(" (cut off: {e})"),
            None => " (the file was complete)".into(),
        },
        args.out.display()
    );
    Ok(Output {
        json: json!({ "input": args.input.display().to_string(), "out": args.out.display().to_string(), "recovered": r }),
        human,
    })
}
