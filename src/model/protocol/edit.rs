//! A protocol edited by field name: a preset and the fields that override
//! it, checked against the field table ([`super::fields`]).

use super::fields::{self, FIELD_COUNT, FIELDS, Field, Value};
use super::{Preset, Protocol};
use crate::error::BasinsError;

/// A preset and the fields that override it: what the CLI's protocol flags,
/// the Python keywords and a scene's `[protocol]` table each say, one
/// optional value per row of [`FIELDS`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ProtocolEdit {
    /// Replaces every accuracy knob; `b_tilde` stays the protocol's own
    /// (the damping is the physics under study, not an accuracy knob).
    pub preset: Option<Preset>,
    values: [Option<Value>; FIELD_COUNT],
}

impl ProtocolEdit {
    /// An edit that names `preset` and changes nothing else.
    pub fn preset(preset: Preset) -> Self {
        ProtocolEdit {
            preset: Some(preset),
            ..Default::default()
        }
    }

    /// Set the field `name` (a flag's spelling too) to `value`, checked
    /// against its row; an unknown name lists the fields.
    pub fn set(&mut self, name: &str, value: Value) -> Result<(), BasinsError> {
        let k = FIELDS
            .iter()
            .position(|f| Some(f) == fields::field(name))
            .ok_or_else(|| {
                BasinsError::invalid(format!(
                    "no protocol field named '{name}' (the fields: {})",
                    fields::names()
                ))
            })?;
        FIELDS[k].check(value).map_err(|why| {
            BasinsError::invalid(format!(
                "protocol field {} = {value} {}",
                FIELDS[k].name, why.0
            ))
        })?;
        self.values[k] = Some(value);
        Ok(())
    }

    /// This edit with `name` set to `value` ([`ProtocolEdit::set`]).
    pub fn with(mut self, name: &str, value: Value) -> Result<Self, BasinsError> {
        self.set(name, value)?;
        Ok(self)
    }

    /// The value given for `name`, if any.
    pub fn get(&self, name: &str) -> Option<Value> {
        let field = fields::field(name)?;
        FIELDS
            .iter()
            .position(|f| f == field)
            .and_then(|k| self.values[k])
    }

    /// The fields given, with their values, in [`FIELDS`]' order.
    pub fn given(&self) -> impl Iterator<Item = (&'static Field, Value)> + '_ {
        FIELDS
            .iter()
            .zip(&self.values)
            .filter_map(|(f, v)| v.map(|v| (f, v)))
    }

    /// Whether it names no preset and sets no field.
    pub fn is_empty(&self) -> bool {
        self.preset.is_none() && self.values.iter().all(Option::is_none)
    }

    /// `protocol` with the preset, then every given field, applied; refused
    /// (naming the field) when the result cannot run.
    pub fn apply(&self, protocol: Protocol) -> Result<Protocol, BasinsError> {
        let mut protocol = match self.preset {
            // It used to reset b_tilde to 1, so `fig2-b0.1.toml --preset
            // reference` ran at b_tilde = 1.
            Some(p) => Protocol {
                b_tilde: protocol.b_tilde,
                ..p.protocol()
            },
            None => protocol,
        };
        for (field, value) in self.given() {
            (field.set)(&mut protocol, value);
        }
        protocol.validate()?;
        Ok(protocol)
    }
}
