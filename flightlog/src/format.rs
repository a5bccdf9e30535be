//! Numbers and names as every log this project writes spells them.

/// Spatial axis names from the force axes (`fx` -> `x`).
pub fn axes<const NF: usize>(force_axes: &[&str; NF]) -> Vec<String> {
    force_axes.iter().map(|a| a.trim_start_matches('f').to_string()).collect()
}

/// Formats numbers with one reusable buffer: the shortest representation
/// that reads back to the same value (ryu); NaN and infinities as `NaN`,
/// `inf`, `-inf`, which every CSV reader parses.
#[derive(Default)]
pub struct Numbers(ryu::Buffer);

impl Numbers {
    /// `v` as text, valid until the next call.
    pub fn format(&mut self, v: f64) -> &str {
        if v.is_finite() {
            self.0.format_finite(v)
        } else if v.is_nan() {
            "NaN"
        } else if v > 0.0 {
            "inf"
        } else {
            "-inf"
        }
    }
}
