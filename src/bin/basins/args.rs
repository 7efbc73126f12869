//! Flags shared by several commands, and their parsers.

use std::path::Path;

use anyhow::Result;
use clap::Args;
use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};

use basins::Choice;
use basins::backend::{BackendChoice, EngineRequest, Selected};
use basins::engine::cpu::CpuLanes;
use basins::gpu::KernelLayout;
use basins::model::classify::Catalogue;
use basins::model::{Precision, Preset, Protocol, ProtocolEdit, Sizes, System};
use basins::scene::{Scene, SceneEdit};

/// The parser of a library [`Choice`]: its names, each with its help line.
pub fn choice<T: Choice + Clone + Send + Sync>() -> impl TypedValueParser<Value = T> {
    PossibleValuesParser::new(
        T::ALL
            .iter()
            .map(|c| PossibleValue::new(c.name()).help(c.help())),
    )
    .map(|name| T::from_name(&name).expect("clap offers only listed names"))
}

/// Protocol flags shared by every command; each overrides the preset.
#[derive(Args, Clone)]
pub struct ProtocolArgs {
    /// Named protocol (the reference is docs/model.md's defaults; each preset's
    /// price and error: docs/accuracy.md).
    #[arg(long, value_parser = choice::<Preset>())]
    pub preset: Option<Preset>,
    /// Damping b_tilde = b sigma_s (0.01 inertial ... 10 overdamped).
    #[arg(long)]
    pub b_tilde: Option<f64>,
    /// Time step in units of the small diameter.
    #[arg(long)]
    pub dt_tilde: Option<f64>,
    /// First compression step in packing fraction.
    #[arg(long)]
    pub dphi: Option<f64>,
    /// Kinetic energy per disk that ends a relaxation.
    #[arg(long)]
    pub k_tol: Option<f64>,
    /// Jamming window V_tol <= V/N <= 2 V_tol.
    #[arg(long)]
    pub v_tol: Option<f64>,
    /// MD steps after which a relaxation fails.
    #[arg(long)]
    pub max_relax_steps: Option<u64>,
    /// Saddle-escape kick per relaxation, in units of sigma_s (0 = off, the
    /// reference and every preset; 1e-9 breaks exact symmetries; see
    /// docs/accuracy.md).
    #[arg(long)]
    pub escape: Option<f64>,
    /// Jam confirmation: K_tol of one more relaxation before a state counts
    /// as jammed (0 = off, the reference; see docs/accuracy.md).
    #[arg(long)]
    pub confirm_k_tol: Option<f64>,
    /// Saddle resolutions: how often a jammed state with an unstable mode is
    /// displaced along it and compressed again (0 = off, the reference; the
    /// escape preset uses 4; see docs/accuracy.md).
    #[arg(long)]
    pub saddle_retries: Option<u32>,
    /// Scale K_tol and confirm_k_tol with the damping: b_tilde^-4 above 1,
    /// (b_tilde / 0.1)^2 below 0.1 (true in escape and quick, false in the
    /// reference; see docs/model.md).
    #[arg(long)]
    pub damping_scaled_k_tol: Option<bool>,
    /// Saddle descent: check jammed states by their dynamical matrix and
    /// relax saddles at their own curvature's damping, in place of the
    /// finder's jam confirmation (true in descent, false in the reference
    /// and the other presets; see docs/accuracy.md).
    #[arg(long)]
    pub saddle_descent: Option<bool>,
    /// Run the saddle resolution's relaxations by FIRE, stopping at the same
    /// residual force (needs saddle descent; true in descent-fire, false
    /// elsewhere; see docs/accuracy.md).
    #[arg(long)]
    pub fire_resolution: Option<bool>,
}

impl ProtocolArgs {
    pub fn edit(&self) -> ProtocolEdit {
        ProtocolEdit {
            preset: self.preset,
            b_tilde: self.b_tilde,
            dt_tilde: self.dt_tilde,
            dphi: self.dphi,
            k_tol: self.k_tol,
            v_tol: self.v_tol,
            max_relax_steps: self.max_relax_steps,
            escape: self.escape,
            confirm_k_tol: self.confirm_k_tol,
            saddle_retries: self.saddle_retries,
            damping_scaled_k_tol: self.damping_scaled_k_tol,
            saddle_descent: self.saddle_descent,
            fire_resolution: self.fire_resolution,
        }
    }

    pub fn apply(&self, protocol: Protocol) -> Result<Protocol> {
        Ok(self.edit().apply(protocol)?)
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
    /// or f32 (its own looser tolerances, see the README).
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
    #[arg(long, default_value_t = 40)]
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
