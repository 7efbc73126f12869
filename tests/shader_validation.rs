//! Every WGSL kernel, after specialisation, parses and validates with naga
//! (all capabilities, f64 included). No device needed; every failure is
//! reported at once, with naga's spans.

use basins::gpu::shader::{FINDER_WGSL, FINDER_WIDE_WGSL, FinderSpec, paint_source};
use basins::gpu::{KernelLayout, Precision};
use basins::model::finder::FinderOptions;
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
        ("reference", Protocol::default()),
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
        &Protocol::default(),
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

/// The `struct` block named `name` of a WGSL source, comments and blank
/// lines dropped.
fn struct_block(source: &str, name: &str) -> String {
    let start = source
        .find(&format!("struct {name} {{"))
        .unwrap_or_else(|| panic!("struct {name} missing"));
    let end = start + source[start..].find("\n}").expect("closing brace");
    source[start..end]
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn both_layouts_declare_the_same_buffer_structs() {
    // The host code (src/gpu/layout.rs, finder.rs) drives both kernels, so
    // their copies of the shared structs must not drift apart.
    for name in ["FinderParams", "FinderControl", "SlotMeta", "OutMeta"] {
        assert_eq!(
            struct_block(FINDER_WGSL, name),
            struct_block(FINDER_WIDE_WGSL, name),
            "struct {name} differs between finder.wgsl and finder_wide.wgsl"
        );
    }
    for binding in 0..7 {
        let line = |s: &str| {
            s.lines()
                .find(|l| l.starts_with(&format!("@group(0) @binding({binding})")))
                .map(str::to_string)
        };
        assert_eq!(
            line(FINDER_WGSL),
            line(FINDER_WIDE_WGSL),
            "binding {binding}"
        );
    }
}
