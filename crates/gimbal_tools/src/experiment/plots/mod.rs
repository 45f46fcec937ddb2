//! SVG figures in the layout of Figures 7–9 of Zhou, Zhang & Mao (2019).
//!
//! Each figure is a 2×2 grid for one tracking experiment:
//!
//! * (a) commanded vs actual payload rate about the tracking axis,
//! * (b) tracking error (actual − commanded) about the tracking axis,
//! * (c), (d) actual payload rate about the two other axes (coupling outputs).
//!
//! Every run (e.g. PI and FSMC) is drawn on every panel in its own colour;
//! the command is drawn as a black dashed line. One legend row under the
//! figure title names the runs and the command (the colours are the same in
//! every panel, so per-panel legends would only hide data).
//!
//! Text is emitted as SVG `<text>` elements by plotters' SVG backend, so no
//! font files (and no plotters `ttf` feature) are needed.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

mod envelope;
mod figure;
mod hold;
mod isolation;

pub use envelope::{HeatCell, write_envelope_svg};
pub use figure::write_experiment_svg;
pub use hold::{HoldCurve, write_hold_svg};
pub use isolation::{IsolationCurve, write_isolation_svg};

/// What plotters' drawing into an SVG string fails with.
pub type DrawError = DrawingAreaErrorKind<std::io::Error>;

/// One panel of the panel-per-axis figures (isolation, hold): f64 on both axes.
type Panel<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// Names a drawn series in the panel's legend with a line in its colour.
fn name_series(series: &mut plotters::chart::SeriesAnno<'_, SVGBackend<'_>>, label: &str, colour: RGBColor) {
    series.label(label).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
}

/// Draws the panel's legend in a framed box at `at`.
fn draw_panel_legend<'b>(chart: &mut Panel<'b, 'b>, at: SeriesLabelPosition) -> Result<(), DrawError> {
    chart.configure_series_labels().position(at).background_style(WHITE.mix(0.8)).border_style(BLACK.mix(0.3)).draw()
}

/// Writes a rendered SVG to `path`, logging it.
fn write_svg(path: &Path, svg: String) -> Result<(), PlotError> {
    std::fs::write(path, svg).map_err(|source| PlotError::Io { path: path.to_path_buf(), source })?;
    log::info!("wrote figure {}", path.display());
    Ok(())
}

/// Figure size in pixels (width, height).
const FIGURE_SIZE: (u32, u32) = (1200, 800);

/// Longest polyline drawn per contiguous segment; longer segments are
/// decimated with a min/max-per-bucket scheme, which keeps every peak.
const MAX_POINTS_PER_SEGMENT: usize = 2400;

/// Height in pixels of the legend row under the figure title.
const LEGEND_HEIGHT: u32 = 30;

/// Maximum number of tick labels on the x and y axes.
const X_TICKS: usize = 10;
/// See [`X_TICKS`].
const Y_TICKS: usize = 8;

/// Fraction of the data span added above and below the data on the y axis.
const Y_MARGIN_FRACTION: f64 = 0.08;

/// Colours of the runs, in order (cycled if there are more runs).
const RUN_COLOURS: [RGBColor; 6] = [
    RGBColor(0x1F, 0x77, 0xB4), // blue
    RGBColor(0xD6, 0x27, 0x28), // red
    RGBColor(0x2C, 0xA0, 0x2C), // green
    RGBColor(0xFF, 0x7F, 0x0E), // orange
    RGBColor(0x94, 0x67, 0xBD), // purple
    RGBColor(0x8C, 0x56, 0x4B), // brown
];

/// Human-readable names of the payload axes x, y, z.
const AXIS_NAMES: [&str; 3] = ["roll", "pitch", "azimuth"];

/// Errors from [`write_experiment_svg`]. Every variant names the output path.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// No runs were given.
    #[error("cannot plot {}: no runs given", .path.display())]
    NoRuns {
        /// Output path of the figure.
        path: PathBuf,
    },
    /// A run has no samples.
    #[error("cannot plot {}: run `{run}` has no samples", .path.display())]
    EmptySeries {
        /// Output path of the figure.
        path: PathBuf,
        /// Name of the offending run.
        run: String,
    },
    /// A run's vectors do not all have the same length.
    #[error(
        "cannot plot {}: run `{run}` has mismatched lengths \
         (t_s {t_len}, command_dps {command_len}, rate_dps {rate_len})",
        .path.display()
    )]
    LengthMismatch {
        /// Output path of the figure.
        path: PathBuf,
        /// Name of the offending run.
        run: String,
        /// Length of `t_s`.
        t_len: usize,
        /// Length of `command_dps`.
        command_len: usize,
        /// Length of `rate_dps`.
        rate_len: usize,
    },
    /// An axis index is not 0, 1 or 2.
    #[error(
        "cannot plot {}: {role} axis index {axis} is out of range \
         (payload axes are 0 = x/roll, 1 = y/pitch, 2 = z/azimuth)",
        .path.display()
    )]
    InvalidAxis {
        /// Output path of the figure.
        path: PathBuf,
        /// Which argument was wrong: `"tracking"` or `"coupling"`.
        role: &'static str,
        /// The offending index.
        axis: usize,
    },
    /// The tracking and coupling axes are not three distinct axes.
    #[error(
        "cannot plot {}: tracking axis {tracking} and coupling axes {coupling:?} \
         must be three distinct axes",
        .path.display()
    )]
    DuplicateAxis {
        /// Output path of the figure.
        path: PathBuf,
        /// The tracking axis index.
        tracking: usize,
        /// The coupling axis indices.
        coupling: [usize; 2],
    },
    /// plotters failed while drawing.
    #[error("cannot plot {}: drawing failed: {source}", .path.display())]
    Draw {
        /// Output path of the figure.
        path: PathBuf,
        /// plotters' error.
        #[source]
        source: DrawError,
    },
    /// Writing the SVG file failed.
    #[error("cannot write SVG {}: {source}", .path.display())]
    Io {
        /// Output path of the figure.
        path: PathBuf,
        /// Underlying I/O error.
        #[source]
        source: std::io::Error,
    },
}
