//! `basins protocol`: the protocol's field table and the presets, or the
//! protocol that a preset and flags make (what every other command would run).

use anyhow::Result;
use clap::Args;

use basins::Choice;
use basins::model::protocol::FIELDS;
use basins::model::{Preset, Protocol};

use crate::args::ProtocolArgs;

#[derive(Args)]
pub struct ProtocolCmdArgs {
    #[command(flatten)]
    pub protocol: ProtocolArgs,
}

pub fn run_protocol(args: ProtocolCmdArgs) -> Result<()> {
    let protocol = args.protocol.apply(Protocol::standard())?;
    println!("runs: {}", protocol.describe());
    println!();
    println!("fields (a flag --NAME, a scene key, a Python keyword each):");
    let width = FIELDS.iter().map(|f| f.name.len()).max().unwrap_or(0);
    for field in FIELDS {
        println!(
            "  {:<width$}  {:<13}  standard {:<7} reference {:<7} {:<13} {}",
            field.name,
            field.effect.name(),
            field.standard().to_string(),
            field.reference().to_string(),
            format!("[{}]", field.kind().name()),
            field.help
        );
        println!("  {:<width$}  range: {}", "", field.range);
    }
    println!();
    println!("presets (--preset NAME; a preset keeps b_tilde):");
    for &preset in Preset::ALL {
        let mark = if preset.primary() { "*" } else { " " };
        println!("  {mark} {:<13} {}", preset.name(), preset.help());
    }
    println!("  (* the two to know; the table of all: docs/model.md, \"Presets\")");
    Ok(())
}
