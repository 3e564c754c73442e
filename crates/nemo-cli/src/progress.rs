//! Progress bars on long work (hidden when stderr is not a terminal, as indicatif does).

use indicatif::{ProgressBar, ProgressStyle};

/// A bar over `frames` frames, labelled `what`.
pub fn frames_bar(frames: usize, what: &str) -> ProgressBar {
    let style =
        ProgressStyle::with_template(&format!("{what} [{{bar:40}}] {{pos}}/{{len}} frames, {{per_sec}}, ETA {{eta}}"))
            .unwrap_or_else(|_| ProgressStyle::default_bar());
    ProgressBar::new(frames as u64).with_style(style)
}
