//! The protocol fields' text boxes: one control per row of the protocol's
//! field table, with the last refusal. Held by the app, shown by the
//! controls panel.

use eframe::egui::{self, Color32};

use crate::model::protocol::{FIELD_COUNT, FIELDS, Kind, Value};
use crate::model::{Protocol, ProtocolEdit};

/// The protocol fields' controls, one per row of the protocol's table: a
/// checkbox for a switch, a text box for a number (tolerances span 25
/// decades, which no slider shows), read when the box loses focus or
/// Enter is pressed, and refused with the table's reason.
#[derive(Default)]
pub struct ProtocolText {
    text: [String; FIELD_COUNT],
    refusal: Option<String>,
}

impl ProtocolText {
    /// Show the controls of `protocol`, applying every accepted change.
    pub fn show(&mut self, ui: &mut egui::Ui, protocol: &mut Protocol) {
        egui::Grid::new("protocol fields grid")
            .num_columns(2)
            .show(ui, |ui| {
                for (k, field) in FIELDS.iter().enumerate() {
                    let label = ui.label(field.name).on_hover_text(field.long_help());
                    let value = (field.get)(protocol);
                    let edited = match (field.kind(), value) {
                        (Kind::Switch, Value::Switch(mut on)) => ui
                            .checkbox(&mut on, "")
                            .labelled_by(label.id)
                            .on_hover_text(field.long_help())
                            .changed()
                            .then_some(Ok(Value::Switch(on))),
                        _ => {
                            let response = ui.add(
                                egui::TextEdit::singleline(&mut self.text[k]).desired_width(90.0),
                            );
                            let response = response.labelled_by(label.id);
                            if !response.has_focus() && !response.lost_focus() {
                                // Not being edited: show the protocol's value.
                                self.text[k] = value.to_string();
                            }
                            (response.lost_focus() && self.text[k] != value.to_string())
                                .then(|| field.parse(&self.text[k]).map_err(|why| why.0))
                        }
                    };
                    ui.end_row();
                    match edited {
                        Some(Ok(new)) => {
                            let edit = ProtocolEdit::default().with(field.name, new);
                            match edit.and_then(|e| e.apply(*protocol)) {
                                Ok(p) => {
                                    *protocol = p;
                                    self.refusal = None;
                                }
                                Err(e) => self.refusal = Some(e.to_string()),
                            }
                        }
                        Some(Err(why)) => {
                            self.refusal = Some(format!("{} = {} {why}", field.name, self.text[k]));
                            self.text[k] = value.to_string();
                        }
                        None => {}
                    }
                }
            });
        if let Some(why) = &self.refusal {
            ui.colored_label(Color32::from_rgb(0xd0, 0x40, 0x40), why);
        }
    }
}
