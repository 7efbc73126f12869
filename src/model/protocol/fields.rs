//! The protocol declared once: one row per field of [`Protocol`], with its
//! kind, valid range, help line and the effect it belongs to. Everything a
//! front end shows or reads of a protocol comes from [`FIELDS`]: the CLI's
//! flags, a scene's `[protocol]` keys and their errors, the Python keywords,
//! stubs and pickling, the explorer's controls, [`Protocol::describe`] and
//! [`Protocol::validate`]. Adding a field is a row here plus its physics
//! (`tests/fields.rs` checks that every front end has every row).

use std::fmt;

use super::{DT_TILDE_MAX, ESCAPE_MAX, Protocol, SADDLE_RETRIES};
use crate::error::BasinsError;
use crate::model::effects::Effect;

/// What a field holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A real number (`f64`).
    Real,
    /// A non-negative integer.
    Count,
    /// On or off.
    Switch,
}

impl Kind {
    /// A placeholder for a value of this kind in usage lines.
    pub fn placeholder(self) -> &'static str {
        match self {
            Kind::Real => "NUMBER",
            Kind::Count => "INTEGER",
            Kind::Switch => "BOOL",
        }
    }

    /// The name front ends show: `number`, `integer`, `true|false`.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Real => "number",
            Kind::Count => "integer",
            Kind::Switch => "true|false",
        }
    }
}

/// A field's value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    Real(f64),
    Count(u64),
    Switch(bool),
}

impl Value {
    pub fn kind(self) -> Kind {
        match self {
            Value::Real(_) => Kind::Real,
            Value::Count(_) => Kind::Count,
            Value::Switch(_) => Kind::Switch,
        }
    }

    /// The same value, bit for bit (`-0.0` is not `0.0`, a NaN is itself).
    pub fn same_as(self, other: Value) -> bool {
        match (self, other) {
            (Value::Real(a), Value::Real(b)) => a.to_bits() == b.to_bits(),
            (a, b) => a == b,
        }
    }

    /// Whether this value switches its effect off (0 or `false`), for the
    /// fields whose range has an off value.
    fn is_off(self) -> bool {
        matches!(
            self,
            Value::Real(0.0) | Value::Count(0) | Value::Switch(false)
        )
    }

    /// The value as an `f64` (a count converted, a switch 0 or 1): for
    /// plots and controls.
    pub fn as_f64(self) -> f64 {
        match self {
            Value::Real(v) => v,
            Value::Count(v) => v as f64,
            Value::Switch(v) => f64::from(u8::from(v)),
        }
    }
}

impl fmt::Display for Value {
    /// The shortest text that reads back as the same value: `1e-20`,
    /// `0.2`, `1e9`, `8`, `true`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Value::Real(v) if v != 0.0 && v.is_finite() && !(1e-3..1e4).contains(&v.abs()) => {
                write!(f, "{v:e}")
            }
            Value::Real(v) => write!(f, "{v}"),
            Value::Count(v) if v >= 1_000_000 && v % 1000 == 0 => write!(f, "{:e}", v as f64),
            Value::Count(v) => write!(f, "{v}"),
            Value::Switch(v) => write!(f, "{v}"),
        }
    }
}

/// The values a field accepts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Range {
    /// A finite number above 0 and at most `max`; `why` says what lies beyond.
    Positive { max: f64, why: &'static str },
    /// 0 (the effect off) or a finite positive number at most `max`.
    OffOrPositive { max: f64, why: &'static str },
    /// An integer from `min` to `max`; 0 switches the effect off when `min` is 0.
    Integer {
        min: u64,
        max: u64,
        why: &'static str,
    },
    /// `true` or `false`.
    Switch,
}

impl Range {
    pub fn kind(self) -> Kind {
        match self {
            Range::Positive { .. } | Range::OffOrPositive { .. } => Kind::Real,
            Range::Integer { .. } => Kind::Count,
            Range::Switch => Kind::Switch,
        }
    }

    /// Whether 0 or `false` means "off" for this range.
    pub fn has_off(self) -> bool {
        match self {
            Range::Positive { .. } => false,
            Range::OffOrPositive { .. } | Range::Switch => true,
            Range::Integer { min, .. } => min == 0,
        }
    }

    /// The bounds as numbers (`None` for a switch): for sliders and checks.
    pub fn bounds(self) -> Option<(f64, f64)> {
        match self {
            Range::Positive { max, .. } => Some((0.0, max)),
            Range::OffOrPositive { max, .. } => Some((0.0, max)),
            Range::Integer { min, max, .. } => Some((min as f64, max as f64)),
            Range::Switch => None,
        }
    }
}

impl fmt::Display for Range {
    /// `positive, at most 0.5`, `0 (off) or positive`, `0 to 16`, `true or false`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let at_most = |max: f64| {
            if max.is_finite() {
                format!(", at most {}", Value::Real(max))
            } else {
                String::new()
            }
        };
        match *self {
            Range::Positive { max, .. } => write!(f, "positive{}", at_most(max)),
            Range::OffOrPositive { max, .. } => write!(f, "0 (off) or positive{}", at_most(max)),
            Range::Integer { min, max, .. } if max == u64::MAX || max == i64::MAX as u64 => {
                write!(f, "an integer from {min}")
            }
            Range::Integer { min, max, .. } => write!(f, "{min} to {max}"),
            Range::Switch => f.write_str("true or false"),
        }
    }
}

/// One field of [`Protocol`].
pub struct Field {
    /// Its name everywhere: the struct field, the scene key, the Python
    /// keyword (the CLI flag is [`Field::flag`]).
    pub name: &'static str,
    pub range: Range,
    /// The part of the protocol it tunes or switches on.
    pub effect: Effect,
    /// One line: what it is, in the model's units.
    pub help: &'static str,
    pub get: fn(&Protocol) -> Value,
    pub set: fn(&mut Protocol, Value),
}

impl fmt::Debug for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name)
    }
}

impl PartialEq for Field {
    fn eq(&self, other: &Field) -> bool {
        self.name == other.name
    }
}

/// Why a value is refused: what is wrong with it, after `name = value`.
#[derive(Clone, Debug, PartialEq)]
pub struct Refusal(pub String);

impl Field {
    pub fn kind(&self) -> Kind {
        self.range.kind()
    }

    /// The CLI flag, without its dashes: the name with `-` for `_`.
    pub fn flag(&self) -> String {
        self.name.replace('_', "-")
    }

    /// Its value in the reference protocol (docs/model.md's defaults).
    pub fn reference(&self) -> Value {
        (self.get)(&Protocol::reference())
    }

    /// Its value in the default protocol, `standard`.
    pub fn standard(&self) -> Value {
        (self.get)(&Protocol::standard())
    }

    /// The help line with its range and both defaults, for `--help`,
    /// tooltips and docstrings.
    pub fn long_help(&self) -> String {
        format!(
            "{} [{}; standard {}, reference {}; effect: {}]",
            self.help,
            self.range,
            self.standard(),
            self.reference(),
            self.effect
        )
    }

    /// Whether `value` is in range; the refusal names what is wrong.
    pub fn check(&self, value: Value) -> Result<(), Refusal> {
        if value.kind() != self.kind() {
            return Err(Refusal(format!("must be {}", self.kind().name())));
        }
        let refuse = |what: String| Err(Refusal(what));
        match (self.range, value) {
            (Range::Positive { .. } | Range::OffOrPositive { .. }, Value::Real(v))
                if !v.is_finite() =>
            {
                refuse("is not a finite number".into())
            }
            (Range::Positive { .. }, Value::Real(v)) if v <= 0.0 => {
                refuse("must be positive".into())
            }
            (Range::OffOrPositive { .. }, Value::Real(v)) if v < 0.0 => {
                refuse("must be 0 (off) or positive".into())
            }
            (Range::Positive { max, why } | Range::OffOrPositive { max, why }, Value::Real(v))
                if v > max =>
            {
                refuse(format!("is above {} ({why})", Value::Real(max)))
            }
            (Range::Integer { min, max, why }, Value::Count(v)) if v < min || v > max => {
                refuse(format!("must be {} ({why})", self.range))
            }
            _ => Ok(()),
        }
    }

    /// `value` read from text (a CLI flag, a form): a number, an integer
    /// (`1e9` too) or `true`/`false`, then checked. The refusal reads after
    /// `name = text`.
    pub fn parse(&self, text: &str) -> Result<Value, Refusal> {
        let text = text.trim();
        let value = match self.kind() {
            Kind::Real => text
                .parse::<f64>()
                .map(Value::Real)
                .map_err(|_| Refusal("is not a number".into()))?,
            Kind::Count => match text.parse::<u64>() {
                Ok(v) => Value::Count(v),
                Err(_) => text
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.fract() == 0.0 && *v >= 0.0 && *v < u64::MAX as f64)
                    .map(|v| Value::Count(v as u64))
                    .ok_or_else(|| Refusal("is not a non-negative integer".into()))?,
            },
            Kind::Switch => match text.to_ascii_lowercase().as_str() {
                "true" => Value::Switch(true),
                "false" => Value::Switch(false),
                _ => return Err(Refusal("is not true or false".into())),
            },
        };
        self.check(value)?;
        Ok(value)
    }

    /// `name=value` for [`Protocol::describe`]; `None` when the value
    /// switches its effect off.
    fn describe(&self, protocol: &Protocol) -> Option<String> {
        let value = (self.get)(protocol);
        (!(self.range.has_off() && value.is_off())).then(|| format!("{}={value}", self.name))
    }
}

fn real(value: Value) -> f64 {
    match value {
        Value::Real(v) => v,
        other => panic!("a real field set to {other:?}: Field::check comes first"),
    }
}

fn count(value: Value) -> u64 {
    match value {
        Value::Count(v) => v,
        other => panic!("a count field set to {other:?}: Field::check comes first"),
    }
}

fn switch(value: Value) -> bool {
    match value {
        Value::Switch(v) => v,
        other => panic!("a switch field set to {other:?}: Field::check comes first"),
    }
}

/// Every field of [`Protocol`], in the order front ends list them.
pub const FIELDS: &[Field] = &[
    Field {
        name: "b_tilde",
        range: Range::Positive {
            max: f64::INFINITY,
            why: "",
        },
        effect: Effect::Dynamics,
        help: "Damping b_tilde = b sigma_s: 0.01 inertial ... 10 overdamped; the physics under study, kept when a preset is named",
        get: |p| Value::Real(p.b_tilde),
        set: |p, v| p.b_tilde = real(v),
    },
    Field {
        name: "dt_tilde",
        range: Range::Positive {
            max: DT_TILDE_MAX,
            why: "the stability limit of the velocity-Verlet step",
        },
        effect: Effect::Dynamics,
        help: "MD time step in units of the small diameter",
        get: |p| Value::Real(p.dt_tilde),
        set: |p, v| p.dt_tilde = real(v),
    },
    Field {
        name: "dphi",
        range: Range::Positive {
            max: 0.1,
            why: "a first compression step of at most 0.1 in packing fraction",
        },
        effect: Effect::Compression,
        help: "First compression step in packing fraction, halved at every reversal of the bisection",
        get: |p| Value::Real(p.dphi),
        set: |p, v| p.dphi = real(v),
    },
    Field {
        name: "k_tol",
        range: Range::Positive {
            max: f64::INFINITY,
            why: "",
        },
        effect: Effect::Stopping,
        help: "Kinetic energy per disk K/N that ends a relaxation",
        get: |p| Value::Real(p.k_tol),
        set: |p, v| p.k_tol = real(v),
    },
    Field {
        name: "v_tol",
        range: Range::Positive {
            max: f64::INFINITY,
            why: "",
        },
        effect: Effect::Compression,
        help: "Jamming window V_tol <= V/N <= 2 V_tol that ends the compression",
        get: |p| Value::Real(p.v_tol),
        set: |p, v| p.v_tol = real(v),
    },
    Field {
        name: "max_relax_steps",
        range: Range::Integer {
            min: 1,
            max: i64::MAX as u64,
            why: "a relaxation needs at least one MD step",
        },
        effect: Effect::Stopping,
        help: "MD steps after which a relaxation fails (relax-failed)",
        get: |p| Value::Count(p.max_relax_steps),
        set: |p, v| p.max_relax_steps = count(v),
    },
    Field {
        name: "escape",
        range: Range::OffOrPositive {
            max: ESCAPE_MAX,
            why: "a seed for buckling, far below the overlaps of V_tol",
        },
        effect: Effect::Kick,
        help: "Seeded kick at the start of every relaxation with contacts, in units of sigma_s",
        get: |p| Value::Real(p.escape),
        set: |p, v| p.escape = real(v),
    },
    Field {
        name: "confirm_k_tol",
        range: Range::OffOrPositive {
            max: f64::INFINITY,
            why: "",
        },
        effect: Effect::Confirmation,
        help: "K/N of the jam confirmation: one more relaxation before a state counts as jammed",
        get: |p| Value::Real(p.confirm_k_tol),
        set: |p, v| p.confirm_k_tol = real(v),
    },
    Field {
        name: "saddle_retries",
        range: Range::Integer {
            min: 0,
            max: 4 * SADDLE_RETRIES as u64,
            why: "each costs a recompression",
        },
        effect: Effect::Retry,
        help: "Rounds of saddle resolution: a jammed state that is not MS is displaced or descended and compressed again",
        get: |p| Value::Count(p.saddle_retries.into()),
        set: |p, v| p.saddle_retries = count(v) as u32,
    },
    Field {
        name: "damping_scaled_k_tol",
        range: Range::Switch,
        effect: Effect::Stopping,
        help: "Scale k_tol and confirm_k_tol with the damping: b_tilde^-4 above 1, (b_tilde / 0.1)^2 below 0.1",
        get: |p| Value::Switch(p.damping_scaled_k_tol),
        set: |p, v| p.damping_scaled_k_tol = switch(v),
    },
    Field {
        name: "saddle_descent",
        range: Range::Switch,
        effect: Effect::Descent,
        help: "Check jammed states by their dynamical matrix and relax saddles down their unstable modes at their own curvature's damping",
        get: |p| Value::Switch(p.saddle_descent),
        set: |p, v| p.saddle_descent = switch(v),
    },
    Field {
        name: "fire_resolution",
        range: Range::Switch,
        effect: Effect::Fire,
        help: "Finish the resolution's relaxations still running after 1e5 damped MD steps by FIRE, at the same residual force",
        get: |p| Value::Switch(p.fire_resolution),
        set: |p, v| p.fire_resolution = switch(v),
    },
    Field {
        name: "settle",
        range: Range::Switch,
        effect: Effect::SoftModes,
        help: "Settle every jammed state: check it again after each relaxation, confirm only a creeping one, step a floppy one along its soft modes",
        get: |p| Value::Switch(p.settle),
        set: |p, v| p.settle = switch(v),
    },
];

/// How many fields [`FIELDS`] has.
pub const FIELD_COUNT: usize = FIELDS.len();

/// The field named `name` (a flag's `-` read as `_`).
pub fn field(name: &str) -> Option<&'static Field> {
    let name = name.replace('-', "_");
    FIELDS.iter().find(|f| f.name == name)
}

/// The field names, comma-separated, for error messages.
pub fn names() -> String {
    FIELDS.iter().map(|f| f.name).collect::<Vec<_>>().join(", ")
}

impl Protocol {
    /// Every field's value, in [`FIELDS`]' order.
    pub fn values(&self) -> [Value; FIELD_COUNT] {
        std::array::from_fn(|k| (FIELDS[k].get)(self))
    }

    /// The `name=value` of every field whose effect is on (see
    /// [`Protocol::describe`]).
    /// Refuse values the finder cannot run with, naming the field.
    pub fn validate(&self) -> Result<(), BasinsError> {
        for field in FIELDS {
            let value = (field.get)(self);
            field.check(value).map_err(|why| {
                BasinsError::invalid(format!("protocol field {} = {value} {}", field.name, why.0))
            })?;
        }
        // The rules between fields: each effect that builds on another.
        if self.saddle_descent && self.saddle_retries == 0 {
            return Err(BasinsError::invalid(
                "protocol field saddle_descent needs saddle_retries >= 1 (the descent rounds it may take; it replaces the finder's jam confirmation)",
            ));
        }
        if self.fire_resolution && !self.saddle_descent {
            return Err(BasinsError::invalid(
                "protocol field fire_resolution needs saddle_descent (FIRE finishes the long relaxations of the saddle descent's resolution)",
            ));
        }
        if self.settle && !self.saddle_descent {
            return Err(BasinsError::invalid(
                "protocol field settle needs saddle_descent (it settles the states of the saddle descent's resolution)",
            ));
        }
        Ok(())
    }

    /// One line for reports: the preset (or "custom"), then `name=value`
    /// of every field whose effect is on, as a scene or a flag spells it.
    pub fn describe(&self) -> String {
        let factor = self.k_tol_factor();
        format!(
            "{} ({}{})",
            self.preset_name().unwrap_or("custom"),
            self.describe_fields().join(", "),
            if factor != 1.0 {
                format!("; k_tol and confirm_k_tol x{factor:.3e} at this damping")
            } else {
                String::new()
            }
        )
    }

    pub(super) fn describe_fields(&self) -> Vec<String> {
        FIELDS.iter().filter_map(|f| f.describe(self)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_field_reads_back_what_it_sets() {
        let mut p = Protocol::reference();
        for (k, field) in FIELDS.iter().enumerate() {
            let new = match field.kind() {
                Kind::Real => Value::Real(1e-7 * (k + 1) as f64),
                Kind::Count => Value::Count(k as u64 + 1),
                Kind::Switch => Value::Switch(!matches!(field.reference(), Value::Switch(true))),
            };
            (field.set)(&mut p, new);
            assert!((field.get)(&p).same_as(new), "{}", field.name);
        }
        // Every field was a different slot: each still holds its value.
        for (k, field) in FIELDS.iter().enumerate() {
            assert!(
                (field.get)(&p).same_as(match field.kind() {
                    Kind::Real => Value::Real(1e-7 * (k + 1) as f64),
                    Kind::Count => Value::Count(k as u64 + 1),
                    Kind::Switch =>
                        Value::Switch(!matches!(field.reference(), Value::Switch(true))),
                }),
                "{} was overwritten by a later field",
                field.name
            );
        }
    }

    #[test]
    fn text_reads_back_as_the_same_value() {
        for field in FIELDS {
            for p in [Protocol::reference(), Protocol::standard()] {
                let v = (field.get)(&p);
                let text = v.to_string();
                assert!(
                    field.parse(&text).unwrap().same_as(v),
                    "{}: {text}",
                    field.name
                );
            }
        }
        let max = field("max_relax_steps").unwrap();
        assert_eq!(max.parse("1e9"), Ok(Value::Count(1_000_000_000)));
        assert_eq!(Value::Count(1_000_000_000).to_string(), "1e9");
        assert!(max.parse("0").is_err() && max.parse("1.5").is_err());
    }

    #[test]
    fn out_of_range_values_say_why() {
        let dt = field("dt-tilde").unwrap();
        assert!(dt.parse("0.6").unwrap_err().0.contains("stability limit"));
        assert!(dt.parse("-1").unwrap_err().0.contains("positive"));
        assert!(dt.parse("nan").unwrap_err().0.contains("finite"));
        assert!(dt.parse("x").unwrap_err().0.contains("not a number"));
        let escape = field("escape").unwrap();
        assert_eq!(escape.parse("0"), Ok(Value::Real(0.0)));
        assert!(escape.parse("1e-3").unwrap_err().0.contains("buckling"));
        let retries = field("saddle_retries").unwrap();
        assert!(retries.parse("17").unwrap_err().0.contains("0 to 16"));
        assert!(field("settle").unwrap().parse("yes").is_err());
        assert!(field("nonsense").is_none());
    }
}
