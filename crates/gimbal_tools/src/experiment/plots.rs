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
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::experiment::time_series::TimeSeries;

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
    #[error("cannot plot {}: drawing failed: {message}", .path.display())]
    Draw {
        /// Output path of the figure.
        path: PathBuf,
        /// plotters' error message.
        message: String,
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

/// One curve of a panel, split at non-finite samples into contiguous segments.
struct Curve {
    label: String,
    colour: RGBColor,
    dashed: bool,
    segments: Vec<Vec<(f64, f64)>>,
}

/// One panel of the figure.
struct Panel {
    title: String,
    curves: Vec<Curve>,
}

/// Write a 2×2 experiment figure (about 1200×800 px) as SVG to `path`.
///
/// Payload axis index 0 = x (roll), 1 = y (pitch), 2 = z (azimuth/yaw).
///
/// * `title`: figure title drawn above the grid.
/// * `tracking_axis`: axis whose rate tracks the command (panels a and b).
/// * `coupling_axes`: the two other axes, shown in panels c and d in the
///   given order (the paper's Figure 7 uses `[1, 0]`, Figure 8 `[2, 0]`,
///   Figure 9 `[2, 1]`).
/// * `runs`: `(legend label, series)` per controller; each is drawn in its
///   own colour on every panel. The command in panel (a) is taken from the
///   first run and drawn black and dashed.
///
/// Non-finite samples (NaN, ±∞) are skipped, leaving a gap in the curve.
/// Long series are decimated (min/max per bucket) to keep the file small.
///
/// # Errors
///
/// Returns an error, without writing the file, if `runs` is empty, a run has
/// no samples, a run's `t_s`, `command_dps` and `rate_dps` differ in length,
/// an axis index is greater than 2, or the three axes are not distinct; and
/// returns [`PlotError::Draw`] / [`PlotError::Io`] if rendering or writing
/// fails (the parent directory must exist).
pub fn write_experiment_svg(
    path: &Path,
    title: &str,
    tracking_axis: usize,
    coupling_axes: [usize; 2],
    runs: &[(&str, &TimeSeries)],
) -> Result<(), PlotError> {
    validate(path, tracking_axis, coupling_axes, runs)?;
    let panels = build_panels(tracking_axis, coupling_axes, runs);

    let mut svg = String::new();
    render(&mut svg, title, &panels).map_err(|message| PlotError::Draw { path: path.to_path_buf(), message })?;
    std::fs::write(path, svg).map_err(|source| PlotError::Io { path: path.to_path_buf(), source })?;
    log::info!("wrote figure {}", path.display());
    Ok(())
}

/// Check the arguments of [`write_experiment_svg`].
fn validate(
    path: &Path,
    tracking_axis: usize,
    coupling_axes: [usize; 2],
    runs: &[(&str, &TimeSeries)],
) -> Result<(), PlotError> {
    let path_buf = || path.to_path_buf();
    if tracking_axis > 2 {
        return Err(PlotError::InvalidAxis { path: path_buf(), role: "tracking", axis: tracking_axis });
    }
    if let Some(&axis) = coupling_axes.iter().find(|&&a| a > 2) {
        return Err(PlotError::InvalidAxis { path: path_buf(), role: "coupling", axis });
    }
    let [c0, c1] = coupling_axes;
    if c0 == c1 || c0 == tracking_axis || c1 == tracking_axis {
        return Err(PlotError::DuplicateAxis { path: path_buf(), tracking: tracking_axis, coupling: coupling_axes });
    }
    if runs.is_empty() {
        return Err(PlotError::NoRuns { path: path_buf() });
    }
    for (name, series) in runs {
        let (t_len, command_len, rate_len) = (series.t_s.len(), series.command_dps.len(), series.rate_dps.len());
        if t_len != command_len || t_len != rate_len {
            return Err(PlotError::LengthMismatch {
                path: path_buf(),
                run: (*name).to_owned(),
                t_len,
                command_len,
                rate_len,
            });
        }
        if t_len == 0 {
            return Err(PlotError::EmptySeries { path: path_buf(), run: (*name).to_owned() });
        }
    }
    Ok(())
}

/// Assemble the four panels' curves from validated runs.
fn build_panels(tracking_axis: usize, coupling_axes: [usize; 2], runs: &[(&str, &TimeSeries)]) -> [Panel; 4] {
    let colour = |i: usize| RUN_COLOURS[i % RUN_COLOURS.len()];
    let run_curves = |f: &dyn Fn(&TimeSeries, usize) -> f64| -> Vec<Curve> {
        runs.iter()
            .enumerate()
            .map(|(i, (name, s))| Curve {
                label: (*name).to_owned(),
                colour: colour(i),
                dashed: false,
                segments: segments(&s.t_s, |k| f(s, k)),
            })
            .collect()
    };
    let name = AXIS_NAMES[tracking_axis];

    // (a) runs first, then the command on top so it stays visible.
    let mut tracking = run_curves(&|s, k| s.rate_dps[k][tracking_axis]);
    let first = runs[0].1;
    tracking.push(Curve {
        label: "command".to_owned(),
        colour: BLACK,
        dashed: true,
        segments: segments(&first.t_s, |k| first.command_dps[k][tracking_axis]),
    });

    let error = run_curves(&|s, k| s.rate_dps[k][tracking_axis] - s.command_dps[k][tracking_axis]);
    let coupling = |letter: char, axis: usize| Panel {
        title: format!("({letter}) {} rate (coupling output)", AXIS_NAMES[axis]),
        curves: run_curves(&|s, k| s.rate_dps[k][axis]),
    };

    [
        Panel { title: format!("(a) {name} rate: command vs actual"), curves: tracking },
        Panel { title: format!("(b) {name} tracking error (actual - command)"), curves: error },
        coupling('c', coupling_axes[0]),
        coupling('d', coupling_axes[1]),
    ]
}

/// Points `(t[k], y(k))`, split at non-finite values, each segment decimated.
fn segments(t: &[f64], y: impl Fn(usize) -> f64) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut current = Vec::new();
    for (k, &tk) in t.iter().enumerate() {
        let yk = y(k);
        if tk.is_finite() && yk.is_finite() {
            current.push((tk, yk));
        } else if !current.is_empty() {
            out.push(decimate(std::mem::take(&mut current)));
        }
    }
    if !current.is_empty() {
        out.push(decimate(current));
    }
    out
}

/// Reduce a polyline to at most about [`MAX_POINTS_PER_SEGMENT`] points by
/// keeping, per bucket of consecutive samples, the minimum and maximum (in
/// sample order), so peaks survive.
fn decimate(points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    if points.len() <= MAX_POINTS_PER_SEGMENT {
        return points;
    }
    let bucket = points.len().div_ceil(MAX_POINTS_PER_SEGMENT / 2);
    let mut out = Vec::with_capacity(MAX_POINTS_PER_SEGMENT + 3);
    // Keep the true end points so the curve spans the full time range.
    out.push(points[0]);
    for chunk in points.chunks(bucket) {
        let (mut lo, mut hi) = (0, 0);
        for (i, p) in chunk.iter().enumerate() {
            if p.1 < chunk[lo].1 {
                lo = i;
            }
            if p.1 > chunk[hi].1 {
                hi = i;
            }
        }
        let (first, second) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        for p in [chunk[first], chunk[second]] {
            if out.last() != Some(&p) {
                out.push(p);
            }
        }
    }
    if let (Some(&last), Some(&end)) = (out.last(), points.last())
        && last != end
    {
        out.push(end);
    }
    out
}

/// Range `[lo, hi]` of the values, widened so it is never empty; `None` if
/// there are no values.
fn span(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// Axis ranges `(x, y)` of a panel, with a margin on y.
fn panel_ranges(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    let points = || panel.curves.iter().flat_map(|c| c.segments.iter().flatten());
    let (x0, x1) = span(points().map(|p| p.0)).unwrap_or((0.0, 1.0));
    let (x0, x1) = if x1 > x0 { (x0, x1) } else { (x0 - 0.5, x1 + 0.5) };
    let (y0, y1) = span(points().map(|p| p.1)).unwrap_or((-1.0, 1.0));
    let scale = y0.abs().max(y1.abs());
    let pad = if y1 - y0 > 1e-9 * scale {
        (y1 - y0) * Y_MARGIN_FRACTION
    } else if scale > 0.0 {
        0.1 * scale
    } else {
        1.0
    };
    ((x0, x1), (y0 - pad, y1 + pad))
}

/// Step between the tick marks plotters places on `[lo, hi]` with at most
/// `max_ticks` ticks: the smallest 1, 2 or 5 × 10^m giving few enough ticks.
fn tick_step(lo: f64, hi: f64, max_ticks: usize) -> f64 {
    let span = hi - lo;
    if !(span > 0.0 && span.is_finite()) {
        return 1.0;
    }
    let first = (span / max_ticks.max(1) as f64).log10().floor() as i32 - 1;
    for exponent in first..first + 8 {
        for mult in [1.0, 2.0, 5.0] {
            let step = mult * 10f64.powi(exponent);
            let ticks = (hi / step).floor() - (lo / step).ceil() + 1.0;
            if ticks <= max_ticks as f64 {
                return step;
            }
        }
    }
    span
}

/// Tick label for `value` on an axis whose ticks are `step` apart: as many
/// decimals as the step needs (more if the value would otherwise be shown
/// wrongly), never "-0", and scientific notation for very small steps or
/// very large values.
fn tick_label(value: f64, step: f64) -> String {
    let step = if step > 0.0 && step.is_finite() { step } else { 1e-3 };
    let tolerance = 1e-6 * step;
    if step < 1e-4 || value.abs() >= 1e6 {
        if value.abs() <= tolerance {
            return "0".to_owned();
        }
        let digits = value.abs().log10().floor() - step.log10().floor();
        let precision = digits.clamp(0.0, 12.0) as usize;
        return format!("{value:.precision$e}");
    }
    let mut decimals = (-step.log10().floor()).clamp(0.0, 12.0) as usize;
    while decimals < 12 {
        let shown: f64 = format!("{value:.decimals$}").parse().unwrap_or(value);
        if (shown - value).abs() <= tolerance {
            break;
        }
        decimals += 1;
    }
    let s = format!("{value:.decimals$}");
    let unsigned = s.trim_start_matches('-');
    if unsigned.chars().all(|c| c == '0' || c == '.') { unsigned.to_owned() } else { s }
}

/// Draw the figure into `svg`; errors are plotters' messages.
fn render(svg: &mut String, title: &str, panels: &[Panel; 4]) -> Result<(), String> {
    let root = SVGBackend::with_string(svg, FIGURE_SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let body = root.titled(title, ("sans-serif", 30)).map_err(|e| e.to_string())?;
    let (legend_area, grid) = body.split_vertically(LEGEND_HEIGHT);
    // Panel (a) holds every run plus the command: use it for the legend.
    draw_legend(&legend_area, &panels[0].curves).map_err(|e| e.to_string())?;
    for (area, panel) in grid.split_evenly((2, 2)).iter().zip(panels) {
        draw_panel(area, panel).map_err(|e| e.to_string())?;
    }
    root.present().map_err(|e| e.to_string())
}

/// Draw a one-row legend (colour marker and label per curve), centred in
/// `area`. Markers are filled `<rect>`s, so each curve in the panels stays
/// exactly one `<polyline>` per contiguous segment.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    curves: &[Curve],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    const MARKER: i32 = 28;
    const GAP: i32 = 8;
    const SPACING: i32 = 36;
    let style = TextStyle::from(("sans-serif", 18).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    let mut widths = Vec::with_capacity(curves.len());
    for curve in curves {
        let (w, _) = area.estimate_text_size(&curve.label, &style)?;
        widths.push(i32::try_from(w).unwrap_or(i32::MAX / 4));
    }
    let total: i32 = widths.iter().map(|w| MARKER + GAP + w + SPACING).sum::<i32>() - SPACING;
    let (width, height) = area.dim_in_pixel();
    let mut x = ((width as i32 - total) / 2).max(0);
    let y = height as i32 / 2;
    for (curve, text_width) in curves.iter().zip(widths) {
        let fill = curve.colour.filled();
        if curve.dashed {
            for x0 in (x..x + MARKER).step_by(10) {
                area.draw(&Rectangle::new([(x0, y - 1), (x0 + 6, y + 1)], fill))?;
            }
        } else {
            area.draw(&Rectangle::new([(x, y - 2), (x + MARKER, y + 1)], fill))?;
        }
        area.draw(&Text::new(curve.label.clone(), (x + MARKER + GAP, y), style.clone()))?;
        x += MARKER + GAP + text_width + SPACING;
    }
    Ok(())
}

/// Draw one panel into its drawing area.
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    panel: &Panel,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let ((x0, x1), (y0, y1)) = panel_ranges(panel);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 22))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(65)
        .build_cartesian_2d(x0..x1, y0..y1)?;

    let x_step = tick_step(x0, x1, X_TICKS);
    let y_step = tick_step(y0, y1, Y_TICKS);
    let x_fmt = |v: &f64| tick_label(*v, x_step);
    let y_fmt = |v: &f64| tick_label(*v, y_step);
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc("°/s")
        .x_labels(X_TICKS)
        .y_labels(Y_TICKS)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .light_line_style(RGBColor(0xEE, 0xEE, 0xEE))
        .bold_line_style(RGBColor(0xD0, 0xD0, 0xD0))
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .draw()?;

    for curve in &panel.curves {
        if curve.segments.is_empty() {
            log::warn!("{}: `{}` has no finite samples", panel.title, curve.label);
        }
        for segment in &curve.segments {
            let points = segment.iter().copied();
            if curve.dashed {
                let style = curve.colour.stroke_width(1);
                chart.draw_series(DashedLineSeries::new(points, 6, 4, style))?;
            } else {
                chart.draw_series(LineSeries::new(points, curve.colour.stroke_width(2)))?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// Temporary directory removed on drop.
    struct TempDir(PathBuf);

    impl TempDir {
        fn new(tag: &str) -> Self {
            static COUNTER: AtomicUsize = AtomicUsize::new(0);
            let dir = std::env::temp_dir().join(format!(
                "gimbal_fsmc_plots_{tag}_{}_{}",
                std::process::id(),
                COUNTER.fetch_add(1, Ordering::Relaxed)
            ));
            std::fs::create_dir_all(&dir).unwrap();
            Self(dir)
        }
    }

    impl Drop for TempDir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    /// A run tracking 10·sin(2π·0.5t) about `axis`, with a small error.
    fn series(n: usize, axis: usize, error_gain: f64) -> TimeSeries {
        let mut s = TimeSeries::default();
        for k in 0..n {
            let t = k as f64 * 0.001;
            let cmd = 10.0 * (std::f64::consts::PI * t).sin();
            let mut command = [0.0; 3];
            command[axis] = cmd;
            let mut rate = [0.0; 3];
            for (j, r) in rate.iter_mut().enumerate() {
                *r = error_gain * (2.0 * std::f64::consts::PI * t + j as f64).cos();
            }
            rate[axis] += cmd;
            s.t_s.push(t);
            s.command_dps.push(command);
            s.rate_dps.push(rate);
            s.effort_nm.push([0.1, 0.2, 0.3]);
        }
        s
    }

    fn count(svg: &str, needle: &str) -> usize {
        svg.matches(needle).count()
    }

    fn polylines_with_stroke(svg: &str, colour: RGBColor) -> usize {
        let stroke = format!("stroke=\"#{:02X}{:02X}{:02X}\"", colour.0, colour.1, colour.2);
        svg.lines().filter(|l| l.trim_start().starts_with("<polyline") && l.contains(&stroke)).count()
    }

    #[test]
    fn writes_svg_with_titles_labels_and_one_path_per_run_per_panel() {
        let dir = TempDir::new("ok");
        let path = dir.0.join("fig7.svg");
        let pi = series(2001, 2, 0.3);
        let fsmc = series(2001, 2, 0.1);
        write_experiment_svg(&path, "Figure 7: azimuth frame tracking", 2, [1, 0], &[("PI", &pi), ("FSMC", &fsmc)])
            .unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        assert!(svg.starts_with("<svg"));
        for text in [
            "Figure 7: azimuth frame tracking",
            "(a) azimuth rate: command vs actual",
            "(b) azimuth tracking error (actual - command)",
            "(c) pitch rate (coupling output)",
            "(d) roll rate (coupling output)",
            "PI",
            "FSMC",
            "command",
        ] {
            assert!(svg.contains(text), "missing text {text:?}");
        }
        assert_eq!(count(&svg, ">\nt (s)\n</text>"), 4);
        assert_eq!(count(&svg, ">\n°/s\n</text>"), 4);
        assert_eq!(polylines_with_stroke(&svg, RUN_COLOURS[0]), 4);
        assert_eq!(polylines_with_stroke(&svg, RUN_COLOURS[1]), 4);
        // The dashed command is drawn in black in panel (a).
        assert!(polylines_with_stroke(&svg, BLACK) > 10);
    }

    #[test]
    fn long_series_are_decimated() {
        let dir = TempDir::new("long");
        let path = dir.0.join("long.svg");
        let run = series(100_001, 0, 0.2);
        write_experiment_svg(&path, "long", 0, [2, 1], &[("PI", &run)]).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        assert_eq!(polylines_with_stroke(&svg, RUN_COLOURS[0]), 4);
        let max_points = svg.lines().filter(|l| l.contains("<polyline")).map(|l| l.matches(',').count()).max().unwrap();
        assert!(max_points <= MAX_POINTS_PER_SEGMENT + 2, "{max_points}");
    }

    #[test]
    fn decimation_keeps_extremes_and_end_points() {
        let points: Vec<(f64, f64)> =
            (0..10_000).map(|k| (k as f64, if k == 4321 { 99.0 } else { (k % 7) as f64 })).collect();
        let out = decimate(points.clone());
        assert!(out.len() <= MAX_POINTS_PER_SEGMENT + 1);
        assert_eq!(out.first(), points.first());
        assert_eq!(out.last(), points.last());
        assert!(out.contains(&(4321.0, 99.0)));
        assert!(out.windows(2).all(|w| w[0].0 < w[1].0));
    }

    #[test]
    fn non_finite_values_leave_gaps_without_panicking() {
        let dir = TempDir::new("nan");
        let path = dir.0.join("nan.svg");
        let mut run = series(500, 1, 0.2);
        run.rate_dps[100] = [f64::NAN; 3];
        run.rate_dps[200][0] = f64::INFINITY;
        run.t_s[300] = f64::NAN;
        let mut all_nan = series(500, 1, 0.2);
        all_nan.rate_dps.iter_mut().for_each(|r| *r = [f64::NAN; 3]);
        write_experiment_svg(&path, "nan", 1, [2, 0], &[("PI", &run), ("broken", &all_nan)]).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        assert!(!svg.contains("NaN"));
        assert!(svg.contains("broken"));
        assert_eq!(polylines_with_stroke(&svg, RUN_COLOURS[1]), 0);
        // Panel (a): t[300] NaN and rate[100] NaN split the curve into 3.
        assert!(polylines_with_stroke(&svg, RUN_COLOURS[0]) >= 4 * 2);
    }

    #[test]
    fn constant_and_single_sample_series_plot() {
        let dir = TempDir::new("const");
        let path = dir.0.join("const.svg");
        let mut run = TimeSeries::default();
        run.t_s.push(0.0);
        run.command_dps.push([0.0; 3]);
        run.rate_dps.push([0.0; 3]);
        write_experiment_svg(&path, "one", 0, [1, 2], &[("PI", &run)]).unwrap();
        assert!(path.exists());
    }

    #[test]
    fn mismatched_lengths_are_rejected() {
        let dir = TempDir::new("mismatch");
        let path = dir.0.join("bad.svg");
        let mut run = series(100, 2, 0.1);
        run.rate_dps.pop();
        let err = write_experiment_svg(&path, "bad", 2, [1, 0], &[("PI", &run)]).unwrap_err();
        assert!(
            matches!(
                &err,
                PlotError::LengthMismatch { run, t_len: 100, command_len: 100, rate_len: 99, .. }
                    if run == "PI"
            ),
            "{err:?}"
        );
        assert!(err.to_string().contains("bad.svg"));
        assert!(!path.exists());
    }

    #[test]
    fn invalid_arguments_are_rejected() {
        let dir = TempDir::new("args");
        let path = dir.0.join("bad.svg");
        let run = series(10, 0, 0.1);
        let empty = TimeSeries::default();
        let runs = [("PI", &run)];
        assert!(matches!(
            write_experiment_svg(&path, "x", 3, [1, 0], &runs),
            Err(PlotError::InvalidAxis { role: "tracking", axis: 3, .. })
        ));
        assert!(matches!(
            write_experiment_svg(&path, "x", 0, [1, 5], &runs),
            Err(PlotError::InvalidAxis { role: "coupling", axis: 5, .. })
        ));
        assert!(matches!(write_experiment_svg(&path, "x", 0, [0, 1], &runs), Err(PlotError::DuplicateAxis { .. })));
        assert!(matches!(write_experiment_svg(&path, "x", 0, [1, 2], &[]), Err(PlotError::NoRuns { .. })));
        assert!(matches!(
            write_experiment_svg(&path, "x", 0, [1, 2], &[("PI", &run), ("empty", &empty)]),
            Err(PlotError::EmptySeries { run, .. }) if run == "empty"
        ));
        assert!(!path.exists());
    }

    #[test]
    fn unwritable_path_gives_io_error_naming_path() {
        let dir = TempDir::new("io");
        let path = dir.0.join("missing_dir").join("fig.svg");
        let run = series(10, 0, 0.1);
        let err = write_experiment_svg(&path, "x", 0, [1, 2], &[("PI", &run)]).unwrap_err();
        assert!(matches!(err, PlotError::Io { .. }), "{err:?}");
        assert!(err.to_string().contains("missing_dir"));
    }

    #[test]
    fn tick_labels_are_tidy() {
        assert_eq!(tick_step(-10.8, 10.8, 8), 5.0);
        assert_eq!(tick_step(0.0, 10.0, 10), 2.0);
        assert_eq!(tick_step(-0.34, 0.34, 8), 0.1);
        assert_eq!(tick_step(-0.034, 0.034, 8), 0.01);
        assert_eq!(tick_label(-10.0, 5.0), "-10");
        assert_eq!(tick_label(-0.0, 0.1), "0.0");
        assert_eq!(tick_label(-1e-17, 0.1), "0.0");
        assert_eq!(tick_label(0.2, 0.1), "0.2");
        assert_eq!(tick_label(0.05, 0.05), "0.05");
        assert_eq!(tick_label(0.25, 0.1), "0.25");
        assert_eq!(tick_label(-0.0001, 0.0001), "-0.0001");
        assert_eq!(tick_label(-2e-5, 1e-5), "-2e-5");
        assert_eq!(tick_label(1.5e-5, 5e-6), "1.5e-5");
        assert_eq!(tick_label(1e-21, 1e-5), "0");
        assert_eq!(tick_label(2e6, 1e6), "2e6");
    }
}

/// One cell of an envelope heat map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeatCell {
    /// Roll of the pose, °.
    pub roll_deg: f64,
    /// Pitch of the pose, °.
    pub pitch_deg: f64,
    /// Worst-axis payload-rate RMS, °/s (`None`: diverged).
    pub rms_dps: Option<f64>,
}

/// Draws the envelope of one controller as a heat map per mapping: pitch
/// across, roll down, each cell coloured by its ratio to the level figure
/// (green 1×, yellow 1.5×, red ≥ 3×; black: diverged) and labelled with the
/// RMS in °/s.
///
/// # Errors
/// [`PlotError::Draw`] / [`PlotError::Io`] if rendering or writing fails.
pub fn write_envelope_svg(path: &Path, title: &str, panels: &[(&str, Vec<HeatCell>)]) -> Result<(), PlotError> {
    let mut svg = String::new();
    render_heat(&mut svg, title, panels).map_err(|message| PlotError::Draw { path: path.to_path_buf(), message })?;
    std::fs::write(path, svg).map_err(|source| PlotError::Io { path: path.to_path_buf(), source })?;
    log::info!("wrote figure {}", path.display());
    Ok(())
}

fn heat_colour(ratio: f64) -> RGBColor {
    // 1× → green, 1.5× → yellow, ≥ 3× → red (log scale in between).
    let x = (ratio.max(1.0).ln() / 3.0_f64.ln()).clamp(0.0, 1.0);
    let lerp = |a: f64, b: f64, t: f64| (a + (b - a) * t).round() as u8;
    let mid = 1.5_f64.ln() / 3.0_f64.ln();
    if x < mid {
        let t = x / mid;
        RGBColor(lerp(60.0, 240.0, t), lerp(170.0, 220.0, t), lerp(80.0, 60.0, t))
    } else {
        let t = (x - mid) / (1.0 - mid);
        RGBColor(lerp(240.0, 210.0, t), lerp(220.0, 50.0, t), lerp(60.0, 40.0, t))
    }
}

fn render_heat(svg: &mut String, title: &str, panels: &[(&str, Vec<HeatCell>)]) -> Result<(), String> {
    let e = |x: &dyn std::fmt::Display| x.to_string();
    let width = 520 * panels.len().max(1) as u32;
    let root = SVGBackend::with_string(svg, (width, 330)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let root = root.titled(title, ("sans-serif", 18)).map_err(|x| e(&x))?;
    let areas = root.split_evenly((1, panels.len().max(1)));
    for ((name, cells), area) in panels.iter().zip(areas) {
        let mut pitches: Vec<f64> = cells.iter().map(|c| c.pitch_deg).collect();
        pitches.sort_by(f64::total_cmp);
        pitches.dedup();
        let mut rolls: Vec<f64> = cells.iter().map(|c| c.roll_deg).collect();
        rolls.sort_by(f64::total_cmp);
        rolls.dedup();
        let level = cells.iter().find(|c| c.roll_deg == 0.0 && c.pitch_deg == 0.0).and_then(|c| c.rms_dps);
        let mut chart = ChartBuilder::on(&area)
            .caption(*name, ("sans-serif", 15))
            .margin(8)
            .x_label_area_size(36)
            .y_label_area_size(44)
            .build_cartesian_2d(0.0..pitches.len() as f64, 0.0..rolls.len() as f64)
            .map_err(|x| e(&x))?;
        let px = pitches.clone();
        let ry = rolls.clone();
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(pitches.len())
            .y_labels(rolls.len())
            .x_label_formatter(&move |v| px.get(*v as usize).map_or(String::new(), |p| format!("{p:.0}")))
            .y_label_formatter(&move |v| ry.get(*v as usize).map_or(String::new(), |r| format!("{r:.0}")))
            .x_desc("pitch, deg")
            .y_desc("roll, deg")
            .draw()
            .map_err(|x| e(&x))?;
        for c in cells {
            let (Some(i), Some(j)) =
                (pitches.iter().position(|&p| p == c.pitch_deg), rolls.iter().position(|&r| r == c.roll_deg))
            else {
                continue;
            };
            let (x0, y0) = (i as f64, j as f64);
            let (fill, label) = match (c.rms_dps, level) {
                (Some(v), Some(l)) => (heat_colour(v / l), format!("{v:.2}")),
                (Some(v), None) => (heat_colour(1.0), format!("{v:.2}")),
                (None, _) => (RGBColor(20, 20, 20), "div.".to_owned()),
            };
            chart
                .draw_series(std::iter::once(Rectangle::new([(x0, y0), (x0 + 1.0, y0 + 1.0)], fill.filled())))
                .map_err(|x| e(&x))?;
            let text_colour = if c.rms_dps.is_none() { WHITE } else { BLACK };
            let style = ("sans-serif", 11).into_font().color(&text_colour).pos(Pos::new(HPos::Center, VPos::Center));
            chart.draw_series(std::iter::once(Text::new(label, (x0 + 0.5, y0 + 0.5), style))).map_err(|x| e(&x))?;
        }
    }
    root.present().map_err(|x| e(&x))?;
    Ok(())
}

/// One curve of the isolation figure: a controller's isolation degree over
/// frequency on each payload axis.
#[derive(Debug, Clone, PartialEq)]
pub struct IsolationCurve {
    /// Legend label (the controller).
    pub label: String,
    /// (frequency, Hz; isolation x, y, z, dB), increasing frequency.
    pub points: Vec<(f64, [f64; 3])>,
}

/// Draws a Bode-style isolation figure: one panel per payload axis (x, y,
/// z), isolation degree in dB over a logarithmic frequency axis, one curve
/// per controller.
///
/// # Errors
/// [`PlotError::NoRuns`] without curves or points; [`PlotError::Draw`] /
/// [`PlotError::Io`] if rendering or writing fails.
pub fn write_isolation_svg(path: &Path, title: &str, curves: &[IsolationCurve]) -> Result<(), PlotError> {
    let has_points = curves.iter().any(|c| c.points.iter().any(|(f, d)| *f > 0.0 && d.iter().all(|x| x.is_finite())));
    if !has_points {
        return Err(PlotError::NoRuns { path: path.to_path_buf() });
    }
    let mut svg = String::new();
    render_isolation(&mut svg, title, curves)
        .map_err(|message| PlotError::Draw { path: path.to_path_buf(), message })?;
    std::fs::write(path, svg).map_err(|source| PlotError::Io { path: path.to_path_buf(), source })?;
    log::info!("wrote figure {}", path.display());
    Ok(())
}

fn render_isolation(svg: &mut String, title: &str, curves: &[IsolationCurve]) -> Result<(), String> {
    let e = |x: &dyn std::fmt::Display| x.to_string();
    let finite = |f: &f64, d: &[f64; 3]| *f > 0.0 && d.iter().all(|x| x.is_finite());
    let all = || curves.iter().flat_map(|c| c.points.iter()).filter(|(f, d)| finite(f, d));
    let (mut x0, mut x1) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY);
    for (f, d) in all() {
        x0 = x0.min(f.log10());
        x1 = x1.max(f.log10());
        for v in d {
            y0 = y0.min(*v);
            y1 = y1.max(*v);
        }
    }
    // Whole decades across, 5 dB steps up and down, 0 dB always in view.
    let (x0, x1) = (x0.floor(), x1.ceil().max(x0.floor() + 1.0));
    let (y0, y1) = ((y0 / 5.0).floor() * 5.0 - 5.0, ((y1.max(0.0)) / 5.0).ceil() * 5.0 + 5.0);
    let root = SVGBackend::with_string(svg, (1200, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let root = root.titled(title, ("sans-serif", 18)).map_err(|x| e(&x))?;
    let areas = root.split_evenly((1, 3));
    for (axis, area) in areas.iter().enumerate() {
        let mut chart = ChartBuilder::on(area)
            .caption(format!("payload {} ({})", ["x", "y", "z"][axis], AXIS_NAMES[axis]), ("sans-serif", 15))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(48)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|x| e(&x))?;
        chart
            .configure_mesh()
            .x_labels(((x1 - x0) as usize) + 1)
            .x_label_formatter(&|v| {
                let f = 10f64.powf(*v);
                if f >= 1.0 { format!("{f:.0}") } else { format!("{f}") }
            })
            .y_labels(Y_TICKS)
            .y_label_formatter(&|v| format!("{v:.0}"))
            .x_desc("base-rate frequency, Hz")
            .y_desc("isolation, dB")
            .draw()
            .map_err(|x| e(&x))?;
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(x0, 0.0), (x1, 0.0)], BLACK.mix(0.4))))
            .map_err(|x| e(&x))?;
        for (k, c) in curves.iter().enumerate() {
            let colour = RUN_COLOURS[k % RUN_COLOURS.len()];
            let pts: Vec<(f64, f64)> =
                c.points.iter().filter(|(f, d)| finite(f, d)).map(|(f, d)| (f.log10(), d[axis])).collect();
            let series = chart.draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2))).map_err(|x| e(&x))?;
            if axis == 0 {
                series
                    .label(c.label.clone())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
            }
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, colour.filled()))).map_err(|x| e(&x))?;
        }
        if axis == 0 {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::LowerRight)
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK.mix(0.3))
                .draw()
                .map_err(|x| e(&x))?;
        }
    }
    root.present().map_err(|x| e(&x))?;
    Ok(())
}

#[cfg(test)]
mod isolation_plot_tests {
    use super::*;

    #[test]
    fn isolation_figure_has_three_panels_and_both_curves() {
        let dir = std::env::temp_dir().join(format!("iso_plot_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("isolation.svg");
        let curve = |label: &str, k: f64| IsolationCurve {
            label: label.into(),
            points: vec![(0.1, [-40.0 * k; 3]), (1.0, [-30.0 * k; 3]), (50.0, [-5.0 * k; 3])],
        };
        write_isolation_svg(&p, "isolation", &[curve("FSMC", 1.0), curve("PI", 0.7)]).unwrap();
        let s = std::fs::read_to_string(&p).unwrap();
        assert!(s.contains("payload x") && s.contains("payload z") && s.contains("FSMC") && s.contains("PI"));
        let empty = IsolationCurve { label: "x".into(), points: vec![] };
        assert!(matches!(write_isolation_svg(&p, "t", &[empty]), Err(PlotError::NoRuns { .. })));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
