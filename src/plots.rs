//! Figures of the paper's analysis (being written).
