//! Every WGSL kernel, after specialisation, parses and validates with naga
//! (all capabilities, f64 included). No device needed; every failure is
//! reported at once, with naga's spans.

use basins::gpu::KernelLayout;
use basins::gpu::layout;
use basins::gpu::shader::{
    BUFFERS_WGSL, FINDER_WGSL, FINDER_WIDE_WGSL, FORCES_WGSL, FinderSpec, STATE_WGSL, paint_source,
};
use basins::model::FinderOptions;
use basins::model::Precision;
use basins::model::{Preset, Protocol, Sizes, System};

fn validate(name: &str, source: &str) -> Result<(), String> {
    let module = naga::front::wgsl::parse_str(source)
        .map_err(|e| format!("{name}: parse error:\n{}", e.emit_to_string(source)))?;
    let mut validator = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    );
    validator
        .validate(&module)
        .map_err(|e| format!("{name}: validation error:\n{}", e.emit_to_string(source)))?;
    Ok(())
}

fn finder_specs() -> Vec<(String, FinderSpec)> {
    let mut specs = Vec::new();
    let protocols = [
        ("reference", Protocol::reference()),
        ("preview", Preset::Preview.protocol()),
    ];
    for (n, sizes) in [
        (2, Sizes::Mono),
        (3, Sizes::Mono),
        (4, Sizes::Bi),
        (16, Sizes::Bi),
        (33, Sizes::Bi),
        (100, Sizes::Mono),
        (100, Sizes::Bi),
    ] {
        let system = System::new(n, sizes).unwrap();
        for precision in [Precision::F64, Precision::F32] {
            for (pname, protocol) in &protocols {
                for shortcut in [true, false] {
                    for layout in [KernelLayout::Thread, KernelLayout::Workgroup] {
                        let options = FinderOptions {
                            no_contact_shortcut: shortcut,
                            ..FinderOptions::default()
                        };
                        let name = format!(
                            "finder N={n} {sizes} {precision} {pname} shortcut={shortcut} layout={layout}"
                        );
                        let spec = FinderSpec::new(&system, protocol, precision, options)
                            .with_layout(layout);
                        if layout == KernelLayout::Thread {
                            let generic = FinderSpec {
                                specialised: false,
                                ..spec.clone()
                            };
                            specs.push((format!("{name} unspecialised"), generic));
                        }
                        specs.push((name, spec));
                    }
                }
            }
        }
    }
    specs
}

#[test]
fn all_shaders_validate() {
    let mut failures = Vec::new();
    let mut checked = 0;
    for (name, spec) in finder_specs() {
        checked += 1;
        if let Err(e) = validate(&name, &spec.source()) {
            failures.push(e);
        }
    }
    checked += 1;
    if let Err(e) = validate("paint", &paint_source()) {
        failures.push(e);
    }
    assert!(checked > 100, "only {checked} shader variants checked");
    assert!(
        failures.is_empty(),
        "{} of {checked} shaders failed:\n\n{}",
        failures.len(),
        failures.join("\n\n")
    );
}

#[test]
fn a_broken_shader_is_reported_with_its_span() {
    // Guards the harness itself: a type error must fail with a located message.
    let system = System::new(3, Sizes::Mono).unwrap();
    let spec = FinderSpec::new(
        &system,
        &Protocol::reference(),
        Precision::F64,
        FinderOptions::default(),
    );
    let broken = spec
        .source()
        .replace("let hdt = 0.5 * dt;", "let hdt = 0.5 * dt + 1u;");
    assert_ne!(broken, spec.source(), "the replaced line must exist");
    let err = validate("broken", &broken).unwrap_err();
    assert!(err.contains("hdt"), "{err}");
}

#[test]
fn the_buffers_are_declared_once_with_the_host_layout() {
    // Both kernels include shaders/shared/buffers.wgsl, so their copies
    // cannot drift apart; the host's structs (src/gpu/layout.rs) must have
    // naga's sizes, member for member.
    for (kernel, source) in [
        ("finder.wgsl", FINDER_WGSL),
        ("finder_wide.wgsl", FINDER_WIDE_WGSL),
    ] {
        assert!(!source.contains("@binding("), "{kernel} declares a binding");
        for name in ["FinderParams", "FinderControl", "SlotMeta", "OutMeta"] {
            assert!(
                !source.contains(&format!("struct {name} ")),
                "{kernel} declares {name} itself"
            );
        }
    }
    assert_eq!(BUFFERS_WGSL.matches("@binding(").count(), 7);
    let system = System::new(4, Sizes::Bi).unwrap();
    for layout in [KernelLayout::Thread, KernelLayout::Workgroup] {
        let spec = FinderSpec::new(
            &system,
            &Protocol::reference(),
            Precision::F64,
            FinderOptions::default(),
        )
        .with_layout(layout);
        let module = naga::front::wgsl::parse_str(&spec.source()).expect("parses");
        let mut seen = 0;
        for (_, ty) in module.types.iter() {
            let (Some(name), naga::TypeInner::Struct { members, span }) = (&ty.name, &ty.inner)
            else {
                continue;
            };
            let host = match name.as_str() {
                "FinderParams" => size_of::<layout::FinderParams>(),
                "FinderControl" => size_of::<layout::FinderControl>(),
                "SlotMeta" => size_of::<layout::SlotMeta>(),
                "OutMeta" => size_of::<layout::OutMeta>(),
                _ => continue,
            };
            seen += 1;
            assert_eq!(*span as usize, host, "{layout}: size of {name}");
            // u32 fields only: member k at byte 4k, as in the #[repr(C)] struct.
            for (k, m) in members.iter().enumerate() {
                assert_eq!(m.offset as usize, 4 * k, "{layout}: {name}.{:?}", m.name);
            }
            assert_eq!(4 * members.len(), host, "{layout}: members of {name}");
        }
        assert_eq!(seen, 4, "{layout}: buffer structs found");
    }
}

#[test]
fn the_state_machine_and_the_interaction_rows_are_written_once() {
    // A fix to the bisection, the jam confirmation or the counters goes into
    // shaders/shared/state.wgsl alone (and the CPU twin), a fix to a contact
    // expression into shaders/shared/forces.wgsl: neither kernel may carry
    // its own copy, and both must include the shared one exactly once.
    let state_fns = [
        "fn inc64(",
        "fn count_md_step(",
        "fn set_scale(",
        "fn skip_contact_free_steps(",
        "fn finish_relaxation(",
        "fn begin_relaxation(",
        "fn relax(",
        "fn advance(",
        "fn start_state(",
        "fn load_state(",
        "fn store_state(",
        "fn record_state(",
        "fn run_slot(",
    ];
    let forces_fns = [
        "fn pair_contact(",
        "fn add_wall_force(",
        "fn add_energy_row(",
        "fn min_contact_free_row(",
    ];
    for (kernel, source) in [
        ("finder.wgsl", FINDER_WGSL),
        ("finder_wide.wgsl", FINDER_WIDE_WGSL),
    ] {
        for name in state_fns.iter().chain(&forces_fns) {
            assert!(!source.contains(name), "{kernel} declares {name}");
        }
        assert!(
            !source.contains("var<private> phi"),
            "{kernel} declares phi"
        );
        assert!(
            !source.contains("delta / (si * si)"),
            "{kernel} writes a wall force out"
        );
    }
    for name in state_fns {
        assert_eq!(STATE_WGSL.matches(name).count(), 1, "{name} in state.wgsl");
    }
    for name in forces_fns {
        assert_eq!(
            FORCES_WGSL.matches(name).count(),
            1,
            "{name} in forces.wgsl"
        );
    }
    let system = System::new(4, Sizes::Bi).unwrap();
    for layout in [KernelLayout::Thread, KernelLayout::Workgroup] {
        let source = FinderSpec::new(
            &system,
            &Protocol::reference(),
            Precision::F64,
            FinderOptions::default(),
        )
        .with_layout(layout)
        .source();
        for name in state_fns.iter().chain(&forces_fns) {
            assert_eq!(source.matches(name).count(), 1, "{layout}: {name}");
        }
        // The jam confirmation's condition, the line fixed three times when
        // each kernel had its own copy.
        assert_eq!(
            source
                .matches("!confirming && confirm_restarts < MAX_CONFIRM_RESTARTS")
                .count(),
            1,
            "{layout}"
        );
    }
}
