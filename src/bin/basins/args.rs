//! Flags shared by several commands, and their parsers.

use std::path::Path;

use anyhow::Result;
use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use clap::{Arg, ArgMatches, Args};

use basins::Choice;
use basins::backend::{BackendChoice, EngineRequest, Selected};
use basins::engine::cpu::CpuLanes;
use basins::gpu::KernelLayout;
use basins::model::classify::Catalogue;
use basins::model::protocol::{FIELDS, Value};
use basins::model::{Precision, Preset, Protocol, ProtocolEdit, Sizes, System};
use basins::scene::{Scene, SceneEdit};

/// The parser of a library [`Choice`]: its names, each with its help line;
/// the choices that are not [`Choice::primary`] are accepted but left out
/// of the list (the flag's help says where they are).
pub fn choice<T: Choice + Clone + Send + Sync>() -> impl TypedValueParser<Value = T> {
    PossibleValuesParser::new(T::ALL.iter().map(|c| {
        PossibleValue::new(c.name())
            .help(c.help())
            .hide(!c.primary())
    }))
    .map(|name| T::from_name(&name).expect("clap offers only listed names"))
}

/// Protocol flags shared by every command: `--preset` and one flag per row
/// of the protocol's field table ([`FIELDS`]), each overriding the preset.
/// Built from the table, so a new field is a new flag with its help, range
/// and defaults.
#[derive(Clone, Debug, Default)]
pub struct ProtocolArgs {
    edit: ProtocolEdit,
}

impl ProtocolArgs {
    pub fn edit(&self) -> ProtocolEdit {
        self.edit
    }

    pub fn apply(&self, protocol: Protocol) -> Result<Protocol> {
        Ok(self.edit.apply(protocol)?)
    }
}

impl clap::FromArgMatches for ProtocolArgs {
    fn from_arg_matches(matches: &ArgMatches) -> Result<Self, clap::Error> {
        let mut edit = ProtocolEdit::default();
        edit.preset = matches.get_one::<Preset>("preset").copied();
        for field in FIELDS {
            if let Some(&value) = matches.get_one::<Value>(field.name) {
                edit.set(field.name, value).map_err(|e| {
                    clap::Error::raw(clap::error::ErrorKind::ValueValidation, e.to_string())
                })?;
            }
        }
        Ok(ProtocolArgs { edit })
    }

    fn update_from_arg_matches(&mut self, matches: &ArgMatches) -> Result<(), clap::Error> {
        *self = Self::from_arg_matches(matches)?;
        Ok(())
    }
}

impl clap::Args for ProtocolArgs {
    fn augment_args(cmd: clap::Command) -> clap::Command {
        let primary: Vec<String> = Preset::PRIMARY
            .iter()
            .map(|p| format!("{} ({})", p.name(), Choice::help(*p)))
            .collect();
        let mut cmd = cmd.arg(
            Arg::new("preset")
                .long("preset")
                .value_name("NAME")
                // Every name is accepted and an unknown one is refused with
                // all of them; the help shows the two a newcomer needs.
                .value_parser(|name: &str| {
                    Preset::from_name(name).ok_or_else(|| {
                        format!(
                            "unknown preset '{name}': expected one of {}",
                            Preset::names()
                        )
                    })
                })
                .help("Named protocol: standard (the default) or reference")
                .long_help(format!(
                    "Named protocol; the fields below override it.\n{}\n{}",
                    primary.join("\n"),
                    Preset::MORE
                ))
                .help_heading("Protocol"),
        );
        for field in FIELDS {
            // clap keeps flag names for the life of the program.
            let flag: &'static str = Box::leak(field.flag().into_boxed_str());
            cmd = cmd.arg(
                Arg::new(field.name)
                    .long(flag)
                    .value_name(field.kind().placeholder())
                    .help(field.help)
                    .long_help(field.long_help())
                    .help_heading("Protocol")
                    .value_parser(move |text: &str| {
                        field
                            .parse(text)
                            .map_err(|why| format!("{} = {text} {}", field.name, why.0))
                    }),
            );
        }
        cmd
    }

    fn augment_args_for_update(cmd: clap::Command) -> clap::Command {
        Self::augment_args(cmd)
    }
}

#[derive(Args, Clone)]
pub struct EngineArgs {
    /// Engine: auto (GPU if an adapter is found, else CPU), cpu, gpu.
    #[arg(long, value_parser = choice::<BackendChoice>(), default_value = "auto")]
    pub backend: BackendChoice,
    /// CPU threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// CPU engine lanes: auto (the widest SIMD this CPU has), scalar, avx,
    /// sse2, portable. Every kind gives the scalar finder's results bit for bit.
    #[arg(long, value_parser = choice::<CpuLanes>(), default_value = "auto")]
    pub cpu_lanes: CpuLanes,
    /// GPU kernel precision: f64 (docs/model.md's protocol, the CPU engine's results)
    /// or f32 (its own looser tolerances: docs/model.md, "Precision").
    #[arg(long, value_parser = choice::<Precision>(), default_value = "f64")]
    pub precision: Precision,
    /// GPU kernel layout: thread (one invocation per trajectory, small N),
    /// workgroup (one workgroup per trajectory, one invocation per disk,
    /// large N) or auto (workgroup from N = 24 on).
    #[arg(long, value_parser = choice::<KernelLayout>(), default_value = "auto")]
    pub gpu_layout: KernelLayout,
}

impl EngineArgs {
    pub fn request(&self) -> EngineRequest {
        EngineRequest {
            backend: self.backend,
            threads: self.threads,
            lanes: self.cpu_lanes,
            precision: self.precision,
            layout: self.gpu_layout,
            device: None,
        }
    }

    /// The engine these flags ask for; a note on what `auto` chose goes to stderr.
    pub fn select(&self) -> Result<Selected> {
        let selected = basins::backend::select(&self.request())?;
        if let Some(note) = &selected.note {
            eprintln!("{note}");
        }
        Ok(selected)
    }
}

/// Slice flags: build a scene without a file, or override one.
#[derive(Args, Clone)]
pub struct SliceArgs {
    /// Number of disks (2..=100).
    #[arg(long)]
    pub n: Option<usize>,
    /// Size classes: mono, or bi (floor(N/2) large disks of ratio 1.4, labelled last).
    #[arg(long)]
    pub sizes: Option<Sizes>,
    /// Label of the free disk.
    #[arg(long)]
    pub free: Option<usize>,
    /// Start of a fixed disk as X,Y; repeat in label order, skipping the free label.
    #[arg(long = "partner", value_parser = parse_pair)]
    pub partners: Vec<[f64; 2]>,
    /// Pixels across.
    #[arg(long)]
    pub width: Option<u32>,
    /// Pixels down.
    #[arg(long)]
    pub height: Option<u32>,
    /// Part of the box the map spans: X0,X1,Y0,Y1.
    #[arg(long, value_parser = parse_window)]
    pub window: Option<[f64; 4]>,
    /// Run K nudged copies of every pixel's start (every coordinate moved by
    /// 1e-15, 1e-6 in f32; docs/determinacy.md): a pixel is determined when
    /// all K + 1 reach one final configuration. Costs K + 1 times the work.
    #[arg(long, value_name = "K")]
    pub nudges: Option<u32>,
}

#[derive(Args, Clone)]
pub struct ProfileFlags {
    /// Measure the distance l over the backbone only (rattlers blur small l).
    #[arg(long)]
    pub exclude_rattlers: bool,
    /// Logarithmic bins of l for S_n(l) and f_n(l).
    #[arg(long, default_value_t = basins::study::analysis::ProfileOptions::default().bins)]
    pub bins: usize,
}

impl ProfileFlags {
    pub fn options(&self) -> basins::study::analysis::ProfileOptions {
        basins::study::analysis::ProfileOptions {
            bins: self.bins,
            exclude_rattlers: self.exclude_rattlers,
            ..Default::default()
        }
    }
}

/// The scene these slice and protocol flags make of `scene`.
pub fn edit_scene(scene: &Scene, slice: &SliceArgs, protocol: &ProtocolArgs) -> Result<Scene> {
    // The library says what a resized scene lacks; here, which flags give it.
    let n = slice.n.unwrap_or(scene.system.n());
    let sizes = slice.sizes.unwrap_or(scene.system.sizes());
    let resized = n != scene.system.n() || sizes != scene.system.sizes();
    if resized && slice.partners.is_empty() {
        System::new(n, sizes)?;
        if scene.slice.partners.len() != n - 1 {
            anyhow::bail!(
                "N = {n} needs {} --partner X,Y flags (every label but the free one, in label order)",
                n - 1
            );
        }
    }
    let edit = SceneEdit {
        n: slice.n,
        sizes: slice.sizes,
        free: slice.free,
        partners: slice.partners.clone(),
        width: slice.width,
        height: slice.height,
        window: slice.window,
        nudges: slice.nudges,
        protocol: protocol.edit(),
        ..SceneEdit::default()
    };
    Ok(edit.apply(scene)?)
}

pub fn load_catalogue(path: Option<&Path>, system: &System) -> Result<Catalogue> {
    Ok(Catalogue::load_for(path, system)?)
}

pub fn parse_pair(s: &str) -> Result<[f64; 2], String> {
    let v = parse_list(s, 2)?;
    Ok([v[0], v[1]])
}

pub fn parse_pixel(s: &str) -> Result<[u32; 2], String> {
    let parts: Vec<&str> = s.split(',').collect();
    match parts.as_slice() {
        [c, r] => Ok([
            c.trim()
                .parse()
                .map_err(|_| format!("'{c}' is not a column"))?,
            r.trim()
                .parse()
                .map_err(|_| format!("'{r}' is not a row"))?,
        ]),
        _ => Err(format!("expected COL,ROW, got '{s}'")),
    }
}

pub fn parse_window(s: &str) -> Result<[f64; 4], String> {
    let v = parse_list(s, 4)?;
    Ok([v[0], v[1], v[2], v[3]])
}

pub fn parse_list(s: &str, len: usize) -> Result<Vec<f64>, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>().map_err(|e| format!("'{t}': {e}")))
        .collect::<Result<_, _>>()?;
    if v.len() != len {
        return Err(format!(
            "expected {len} comma-separated numbers, got {}",
            v.len()
        ));
    }
    if let Some(bad) = v.iter().find(|x| !x.is_finite()) {
        return Err(format!("{bad} is not a finite number"));
    }
    Ok(v)
}
