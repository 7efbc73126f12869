//! Named choices (presets, precisions, colour modes, backends, layouts):
//! every enum a user picks by name says its names here once, so that scene
//! files, the CLI and the explorer read and print them alike. The library
//! does not depend on the CLI crate: the binary turns these into its
//! parsers.

/// An enum chosen by name.
pub trait Choice: Copy + Sized + 'static {
    /// Every value, in the order help lists them.
    const ALL: &'static [Self];
    /// The name users type (lower case).
    fn name(self) -> &'static str;
    /// One line for `--help`.
    fn help(self) -> &'static str {
        ""
    }
    /// Whether help shows it among the first few: a choice that is not is
    /// still accepted, and its help names where the rest are listed.
    fn primary(self) -> bool {
        true
    }
    /// The value named `name` (case-insensitive).
    fn from_name(name: &str) -> Option<Self> {
        Self::ALL
            .iter()
            .copied()
            .find(|c| c.name().eq_ignore_ascii_case(name))
    }
    /// The names, comma-separated, for error messages.
    fn names() -> String {
        Self::ALL
            .iter()
            .map(|c| c.name())
            .collect::<Vec<_>>()
            .join(", ")
    }
}
