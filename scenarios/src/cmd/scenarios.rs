//! `hexskin scenarios [--extract DIR]`: the shipped scenarios — which files, and the folder they
//! are read from (`crate::data`) — or a copy of them to edit (`DIR/configs`, then
//! `HEXSKIN_DATA=DIR`).

use std::path::PathBuf;

use serde_json::json;

use crate::{CliError, Common, Output, data};

#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Write the shipped scenarios to DIR/configs (which must not exist), to edit them and run
    /// them with HEXSKIN_DATA=DIR.
    #[arg(long, value_name = "DIR")]
    pub extract: Option<PathBuf>,
}

pub fn run(args: &Args, _common: &Common) -> Result<Output, CliError> {
    if let Some(dir) = &args.extract {
        std::fs::create_dir_all(dir).map_err(|e| {
            CliError::runtime(format!("{}: cannot create folder: {e}", dir.display()))
        })?;
        let n = data::extract(dir)?;
        let target = dir.join("configs");
        return Ok(Output {
            json: json!({ "extracted": target.display().to_string(), "files": n }),
            human: format!(
                "wrote {n} files to {}; run them with HEXSKIN_DATA={}",
                target.display(),
                dir.display()
            ),
        });
    }
    let from = data::data_dir()?.join("configs");
    let files: Vec<String> = data::shipped()
        .iter()
        .map(|(p, _)| p.display().to_string())
        .collect();
    let mut human = format!("shipped scenarios, read from {}:\n", from.display());
    for f in &files {
        human.push_str(&format!("  {f}\n"));
    }
    Ok(Output {
        json: json!({ "folder": from.display().to_string(), "files": files }),
        human,
    })
}
