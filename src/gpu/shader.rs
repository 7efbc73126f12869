//! WGSL sources and their specialisation.
//!
//! Every kernel is specialised at pipeline creation by a generated prelude of
//! `const` declarations (N, size classes, precision, protocol constants,
//! status codes) prepended to the flat kernel file and its shared pieces, so a
//! kernel never branches at run time on what a scene never changes.
//! Constants are written as abstract-float literals in Rust's shortest
//! round-trip form: naga parses them exactly and converts them to the
//! kernel's `real` (exact for f64, rounded to nearest for f32).

use super::layout::EMPTY;
use crate::model::FinderOptions;
use crate::model::contact::COINCIDENT;
use crate::model::finder::MAX_CONFIRM_RESTARTS;
use crate::model::precision::{F32Protocol, KernelProtocol, Precision};
use crate::model::{Protocol, Status, System};

pub const COMMON_WGSL: &str = include_str!("../../shaders/shared/common.wgsl");
pub const FORCES_WGSL: &str = include_str!("../../shaders/shared/forces.wgsl");
pub const BUFFERS_WGSL: &str = include_str!("../../shaders/shared/buffers.wgsl");
pub const STATE_WGSL: &str = include_str!("../../shaders/shared/state.wgsl");
pub const FINDER_WGSL: &str = include_str!("../../shaders/finder.wgsl");
pub const FINDER_WIDE_WGSL: &str = include_str!("../../shaders/finder_wide.wgsl");
pub const PAINT_WGSL: &str = include_str!("../../shaders/paint.wgsl");

/// Threads per workgroup of the finder (one thread per slot).
pub const FINDER_WORKGROUP: u32 = 64;
/// Smallest workgroup of the wide finder: one NVIDIA warp (half an AMD
/// wave64), so a workgroup never leaves most of a hardware SIMD group idle.
pub const WIDE_MIN_WORKGROUP: u32 = 32;
/// Largest workgroup of the wide finder. Up to N = 128 every invocation owns
/// one disk; beyond, disks are strided over the invocations. 128 keeps the
/// tree reductions at 7 levels and fits every device (WebGPU's minimum
/// limit is 256 invocations).
pub const WIDE_MAX_WORKGROUP: u32 = 128;
/// `--gpu-layout auto` takes the wide layout from this many disks on (see
/// [`KernelLayout::resolve`]).
pub const WIDE_FROM_N: usize = 24;

/// How the finder maps trajectories onto the device.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum KernelLayout {
    /// By N: `thread` below [`WIDE_FROM_N`] disks, `workgroup` from there.
    #[default]
    Auto,
    /// One invocation per trajectory (`shaders/finder.wgsl`): all of its
    /// state in private arrays, O(N^2) pair loop per invocation. Best for
    /// small N.
    Thread,
    /// One workgroup per trajectory (`shaders/finder_wide.wgsl`): one
    /// invocation per disk, positions in workgroup memory, tree reductions.
    /// For large N.
    Workgroup,
}

impl KernelLayout {
    /// The layout a batch of `n`-disk trajectories runs with (never `Auto`).
    ///
    /// The threshold is argued, not measured on a GPU (untested on real
    /// hardware; see docs/gpu.md): the thread layout keeps `7N` reals
    /// (x, v, f, sigma, Kahan terms) per invocation, 1.3 KiB in f64 at
    /// N = 24, far beyond the registers an invocation gets at useful
    /// occupancy (~32-64 32-bit registers), so its pair loop runs out of
    /// spilled local memory and occupancy collapses, while the wide layout
    /// keeps a few registers per invocation, positions in shared memory,
    /// and fills at least 75% of a 32-lane warp from N = 24.
    pub fn resolve(self, n: usize) -> KernelLayout {
        match self {
            KernelLayout::Auto if n >= WIDE_FROM_N => KernelLayout::Workgroup,
            KernelLayout::Auto => KernelLayout::Thread,
            other => other,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            KernelLayout::Auto => "auto",
            KernelLayout::Thread => "thread",
            KernelLayout::Workgroup => "workgroup",
        }
    }
}

impl crate::Choice for KernelLayout {
    const ALL: &'static [Self] = &[
        KernelLayout::Auto,
        KernelLayout::Thread,
        KernelLayout::Workgroup,
    ];
    fn name(self) -> &'static str {
        KernelLayout::name(self)
    }
    fn help(self) -> &'static str {
        match self {
            KernelLayout::Auto => "by N: thread for small N, workgroup from there",
            KernelLayout::Thread => "one invocation per trajectory (small N)",
            KernelLayout::Workgroup => "one workgroup per trajectory (large N)",
        }
    }
}

impl std::fmt::Display for KernelLayout {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Invocations per workgroup of the wide finder for `n` disks: the next
/// power of two (the tree reductions need one), within
/// [`WIDE_MIN_WORKGROUP`, `WIDE_MAX_WORKGROUP`].
pub fn wide_workgroup(n: usize) -> u32 {
    (n.next_power_of_two() as u32).clamp(WIDE_MIN_WORKGROUP, WIDE_MAX_WORKGROUP)
}
/// Threads per workgroup side of the painter.
pub const PAINT_WORKGROUP: u32 = 8;

/// Everything a finder pipeline is specialised with.
#[derive(Clone, Debug, PartialEq)]
pub struct FinderSpec {
    pub n: usize,
    pub n_small: usize,
    pub a_small: f64,
    pub a_large: f64,
    /// `pi * sum_i a_i^2`, computed on the host as the CPU does at run time.
    pub pi_sum_a2: f64,
    pub precision: Precision,
    pub protocol: KernelProtocol,
    pub shortcut: bool,
    /// Thread or Workgroup (never Auto).
    pub layout: KernelLayout,
    /// Invocations per workgroup.
    pub workgroup: u32,
    /// `true` (always, but in the ablation): N, the sizes, the protocol and
    /// the shortcut flag are `const`s the shader compiler folds. `false`
    /// makes them run-time values (private arrays sized for
    /// [`UNSPECIALISED_N_CAP`] disks), the kernel a generic engine would
    /// ship; the same packings, though not bit for bit (the compiler may round
    /// run-time expressions differently). Thread layout only.
    pub specialised: bool,
    /// The wide kernel evaluates forces through an exact Verlet list
    /// (`FinderOptions::neighbour_list`, from [`WIDE_LIST_MIN_N`] disks;
    /// bitwise the pair loop's forces). Workgroup layout only.
    pub neighbour_list: bool,
}

/// From this many disks on the wide kernel runs its neighbour list.
/// Measured on lavapipe (`basins bench --n 16,32,64,100 --gpu`, docs/gpu.md,
/// "The neighbour list"), list against pair loop: 0.74x at N = 16, 0.82x at
/// 24, 2.0x at 32, 4.6x at 100; below 32 the coverage test's reduction costs
/// more than the pairs it skips.
pub const WIDE_LIST_MIN_N: usize = 32;

/// Whether the wide kernel runs its neighbour list for `n` disks under
/// `options`: the one rule the spec, the loop model and the bench share.
pub fn wide_lists(n: usize, options: FinderOptions) -> bool {
    options.neighbour_list && n >= WIDE_LIST_MIN_N
}

/// Partners a disk's list holds in the wide kernel; a disk with more runs
/// the full pair loop (exact either way). Jammed bidisperse disks have at
/// most ~10 within the skin.
pub const WIDE_LIST_CAPACITY: usize = 24;

/// Disks the private arrays of the unspecialised kernel hold (more when the
/// scene has more): the explorer's range of N.
pub const UNSPECIALISED_N_CAP: usize = 16;

impl FinderSpec {
    /// The spec of `system` and `protocol` at `precision` (f32 applies the
    /// [`F32Protocol`]).
    pub fn new(
        system: &System,
        protocol: &Protocol,
        precision: Precision,
        options: FinderOptions,
    ) -> FinderSpec {
        let rel = system.relative_diameters();
        let n_small = system.n_small();
        FinderSpec {
            n: system.n(),
            n_small,
            a_small: rel[0],
            a_large: if n_small < rel.len() {
                rel[n_small]
            } else {
                rel[0]
            },
            pi_sum_a2: std::f64::consts::PI * system.sum_a2(),
            precision,
            protocol: match precision {
                Precision::F64 => KernelProtocol::f64(protocol),
                Precision::F32 => F32Protocol::from_protocol(protocol).kernel,
            },
            shortcut: options.no_contact_shortcut,
            layout: KernelLayout::Thread,
            workgroup: FINDER_WORKGROUP,
            specialised: true,
            neighbour_list: options.neighbour_list,
        }
    }

    /// This spec in `layout` (`Auto` resolved by N).
    pub fn with_layout(mut self, layout: KernelLayout) -> FinderSpec {
        self.layout = layout.resolve(self.n);
        self.workgroup = match self.layout {
            KernelLayout::Workgroup => wide_workgroup(self.n),
            _ => FINDER_WORKGROUP,
        };
        self
    }

    /// Whether the kernel of this spec runs the neighbour list.
    pub fn listed(&self) -> bool {
        self.layout == KernelLayout::Workgroup
            && wide_lists(
                self.n,
                FinderOptions {
                    neighbour_list: self.neighbour_list,
                    ..FinderOptions::default()
                },
            )
    }

    /// Disks per invocation of the wide kernel (1 up to N = 128).
    pub fn disks_per_invocation(&self) -> usize {
        self.n.div_ceil(self.workgroup as usize)
    }

    /// Bytes of workgroup memory of the wide kernel: positions, the two
    /// reduction arrays, the published meta, claim and ring place.
    pub fn workgroup_storage(&self) -> usize {
        match self.layout {
            KernelLayout::Workgroup => {
                let wg = self.workgroup as usize;
                2 * self.n * self.real_size()
                    + wg * (self.real_size() + 4)
                    + std::mem::size_of::<super::layout::SlotMeta>()
                    + 16
            }
            _ => 0,
        }
    }

    /// Kahan-compensated position updates (the f32 kernel, see [`F32Protocol`]).
    pub fn compensated(&self) -> bool {
        self.precision == Precision::F32
    }
    /// Reals per slot in `slot_real`: x, v, then phi, dphi, direction,
    /// v_per_n, then the compensation of x when [`Self::compensated`].
    pub fn slot_reals(&self) -> usize {
        4 * self.n + 4 + if self.compensated() { 2 * self.n } else { 0 }
    }
    /// Reals per record in `out_real`: positions, phi, v_per_n.
    pub fn out_reals(&self) -> usize {
        2 * self.n + 2
    }
    /// Bytes of one `real`.
    pub fn real_size(&self) -> usize {
        match self.precision {
            Precision::F64 => 8,
            Precision::F32 => 4,
        }
    }

    /// The `const` prelude of this spec.
    pub fn prelude(&self) -> String {
        let p = &self.protocol;
        let real_max = match self.precision {
            Precision::F64 => f64::MAX,
            Precision::F32 => f64::from(f32::MAX),
        };
        let mut s = String::new();
        let mut line = |l: String| {
            s.push_str(&l);
            s.push('\n');
        };
        line("// Generated by src/gpu/shader.rs (FinderSpec::prelude).".into());
        line(format!("// Layout: {}.", self.layout));
        line(format!("alias real = {};", self.precision.name()));
        // What a scene changes: constants of a specialised kernel, run-time
        // values of the unspecialised one (see `Self::specialised`).
        let real_ty = "real";
        let mut scene: Vec<(&str, &str, String)> = vec![
            ("N", "u32", format!("{}u", self.n)),
            ("N2", "u32", format!("{}u", 2 * self.n)),
            ("N_SMALL", "u32", format!("{}u", self.n_small)),
            ("A_SMALL", real_ty, lit(self.a_small)),
            ("A_LARGE", real_ty, lit(self.a_large)),
            ("PI_SUM_A2", real_ty, lit(self.pi_sum_a2)),
            ("B_TILDE", real_ty, lit(p.b_tilde)),
            ("DT_TILDE", real_ty, lit(p.dt_tilde)),
            ("DPHI0", real_ty, lit(p.dphi)),
            ("K_TOL", real_ty, lit(p.k_tol)),
            ("V_TOL", real_ty, lit(p.v_tol)),
            ("DPHI_MIN", real_ty, lit(p.dphi_min)),
            ("PHI_MAX", real_ty, lit(p.phi_max)),
            ("ESCAPE", real_ty, lit(p.escape)),
            ("CONFIRM_K_TOL", real_ty, lit(p.confirm_k_tol)),
            (
                "MAX_RELAX",
                "vec2<u32>",
                format!(
                    "vec2<u32>({}u, {}u)",
                    p.max_relax_steps as u32,
                    (p.max_relax_steps >> 32) as u32
                ),
            ),
            ("SHORTCUT", "bool", self.shortcut.to_string()),
            ("SLOT_REALS", "u32", format!("{}u", self.slot_reals())),
            ("OUT_REALS", "u32", format!("{}u", self.out_reals())),
        ];
        let generic = !self.specialised && self.layout != KernelLayout::Workgroup;
        if generic {
            let cap = self.n.max(UNSPECIALISED_N_CAP);
            line(format!("const N_CAP: u32 = {cap}u;"));
            line(format!("const N2_CAP: u32 = {}u;", 2 * cap));
            for (name, ty, _) in &scene {
                line(format!("var<private> {name}: {ty};"));
            }
            // `params.opaque_zero` is 0 at run time but unknown to the shader
            // compiler, so nothing below can be folded; `v + 0.0` is exact.
            line("fn load_scene() {".into());
            line("    let z = params.opaque_zero;".into());
            for (name, ty, value) in scene.drain(..) {
                let expr = match ty {
                    "u32" => format!("{value} + z"),
                    "bool" if value == "true" => "z == 0u".to_string(),
                    "bool" => "z != 0u".to_string(),
                    "vec2<u32>" => format!("{value} + vec2<u32>(z)"),
                    _ => format!("{value} + real(z)"),
                };
                line(format!("    {name} = {expr};"));
            }
            line("}".into());
        } else {
            for (name, ty, value) in scene.drain(..) {
                line(format!("const {name}: {ty} = {value};"));
            }
            line("const N_CAP: u32 = N;".into());
            line("const N2_CAP: u32 = N2;".into());
            line("fn load_scene() {}".into());
        }
        line(format!("const COINCIDENT: real = {};", lit(COINCIDENT)));
        line(format!(
            "const MAX_CONFIRM_RESTARTS: u32 = {MAX_CONFIRM_RESTARTS}u;"
        ));
        line(format!("const REAL_MAX: real = {};", lit(real_max)));
        // The CPU's `s_free * (1.0 - 1e-9)`, folded in f64 like rustc does.
        line(format!("const FREE_MARGIN: real = {};", lit(1.0 - 1e-9)));
        line(format!("const COMPENSATED: bool = {};", self.compensated()));
        line(format!("const WG: u32 = {}u;", self.workgroup));
        if self.layout == KernelLayout::Workgroup {
            let dpt = self.disks_per_invocation();
            line(format!("const DPT: u32 = {dpt}u;"));
            line(format!("const DPT2: u32 = {}u;", 2 * dpt));
            let cap = if self.listed() { WIDE_LIST_CAPACITY } else { 1 };
            line(format!("const LISTED: bool = {};", self.listed()));
            line(format!("const NB_CAP: u32 = {cap}u;"));
            line(format!("const NB_LEN: u32 = {}u;", dpt * cap));
            line(format!(
                "const LIST_SKIN: real = {};",
                lit(crate::model::contact::NeighbourList::SKIN)
            ));
            line(format!(
                "const A_MAX: real = {};",
                lit(self.a_small.max(self.a_large))
            ));
        }
        line(format!("const EMPTY: u32 = {EMPTY}u;"));
        for status in Status::ALL {
            let name = status.name().to_uppercase().replace('-', "_");
            line(format!("const STATUS_{name}: u32 = {}u;", status.code()));
        }
        // `opaque(a)` is `a`, hidden from the optimiser (see FinderParams::
        // opaque_zero); only the compensated f32 kernel needs it, and f64
        // cannot be bitcast to a 32-bit integer.
        match self.precision {
            Precision::F32 => s.push_str(
                "fn opaque(a: real) -> real { return bitcast<real>(bitcast<u32>(a) | params.opaque_zero); }\n",
            ),
            Precision::F64 => s.push_str("fn opaque(a: real) -> real { return a; }\n"),
        }
        s
    }

    /// The full finder source: prelude, shared pieces (the per-disk
    /// interaction rows and the scalar state machine), the layout's kernel.
    pub fn source(&self) -> String {
        let kernel = match self.layout {
            KernelLayout::Workgroup => FINDER_WIDE_WGSL,
            _ => FINDER_WGSL,
        };
        format!(
            "{}\n{COMMON_WGSL}\n{BUFFERS_WGSL}\n{FORCES_WGSL}\n{STATE_WGSL}\n{kernel}",
            self.prelude()
        )
    }
}

/// An abstract-float WGSL literal that parses back to exactly `v`.
fn lit(v: f64) -> String {
    // `{:e}` is Rust's shortest round-trip form, e.g. `1e-25`, `1.4e0`,
    // and is valid WGSL (`[0-9]+[eE][+-]?[0-9]+` or with a fraction).
    format!("{v:e}")
}

/// The painter's source (no specialisation).
pub fn paint_source() -> String {
    PAINT_WGSL.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Sizes;

    #[test]
    fn literals_round_trip() {
        for v in [
            1e-25,
            0.05,
            1.4,
            1.0 - 1e-9,
            f64::MAX,
            std::f64::consts::PI * 3.0,
        ] {
            assert_eq!(lit(v).parse::<f64>().unwrap(), v);
        }
        assert_eq!(lit(1.0), "1e0");
    }

    #[test]
    fn auto_layout_and_wide_workgroup_by_n() {
        assert_eq!(KernelLayout::Auto.resolve(3), KernelLayout::Thread);
        assert_eq!(KernelLayout::Auto.resolve(23), KernelLayout::Thread);
        assert_eq!(KernelLayout::Auto.resolve(24), KernelLayout::Workgroup);
        assert_eq!(KernelLayout::Thread.resolve(100), KernelLayout::Thread);
        assert_eq!(KernelLayout::Workgroup.resolve(2), KernelLayout::Workgroup);
        assert_eq!(wide_workgroup(3), 32);
        assert_eq!(wide_workgroup(33), 64);
        assert_eq!(wide_workgroup(100), 128);
        assert_eq!(wide_workgroup(300), 128);
        let sys = System::new(100, Sizes::Mono).unwrap();
        let spec = FinderSpec::new(
            &sys,
            &Protocol::reference(),
            Precision::F64,
            FinderOptions::default(),
        )
        .with_layout(KernelLayout::Auto);
        assert_eq!(spec.layout, KernelLayout::Workgroup);
        assert_eq!(spec.disks_per_invocation(), 1);
        assert!(spec.prelude().contains("const DPT: u32 = 1u;"));
        assert!(spec.source().contains("var<workgroup> x"));
    }

    #[test]
    fn the_unspecialised_prelude_reads_the_scene_at_run_time() {
        let sys = System::new(3, Sizes::Mono).unwrap();
        let spec = FinderSpec::new(
            &sys,
            &Protocol::reference(),
            Precision::F64,
            FinderOptions::default(),
        );
        let special = spec.prelude();
        assert!(special.contains("const K_TOL: real = 1e-25;"), "{special}");
        assert!(special.contains("const N2_CAP: u32 = N2;"), "{special}");
        let generic = FinderSpec {
            specialised: false,
            ..spec
        }
        .prelude();
        for name in ["N", "K_TOL", "SHORTCUT", "MAX_RELAX", "A_SMALL"] {
            assert!(
                !generic.contains(&format!("const {name}:")),
                "{name} still a constant:\n{generic}"
            );
            assert!(
                generic.contains(&format!("var<private> {name}:")),
                "{generic}"
            );
        }
        assert!(generic.contains("K_TOL = 1e-25 + real(z);"), "{generic}");
        assert!(generic.contains("SHORTCUT = z == 0u;"), "{generic}");
        assert!(generic.contains("const N2_CAP: u32 = 32u;"), "{generic}");
    }

    #[test]
    fn prelude_names_status_codes_and_sizes() {
        let sys = System::new(4, Sizes::Bi).unwrap();
        let spec = FinderSpec::new(
            &sys,
            &Protocol::reference(),
            Precision::F64,
            FinderOptions::default(),
        );
        let p = spec.prelude();
        assert!(p.contains("const N_SMALL: u32 = 2u;"), "{p}");
        assert!(p.contains("const A_LARGE: real = 1.4e0;"), "{p}");
        assert!(
            p.contains("const STATUS_BISECTION_STALLED: u32 = 3u;"),
            "{p}"
        );
        assert!(
            p.contains("const MAX_RELAX: vec2<u32> = vec2<u32>(1000000000u, 0u);"),
            "{p}"
        );
    }
}
