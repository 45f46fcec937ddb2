//! The 2×2 experiment figure (Figures 7–9): command and rate, tracking
//! error, and the two coupling rates.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{
    AXIS_NAMES, DrawError, FIGURE_SIZE, LEGEND_HEIGHT, MAX_POINTS_PER_SEGMENT, PlotError, RUN_COLOURS, X_TICKS,
    Y_MARGIN_FRACTION, Y_TICKS, write_svg,
};
use crate::experiment::time_series::TimeSeries;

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
    render(&mut svg, title, &panels).map_err(|source| PlotError::Draw { path: path.to_path_buf(), source })?;
    write_svg(path, svg)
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
fn render(svg: &mut String, title: &str, panels: &[Panel; 4]) -> Result<(), DrawError> {
    let root = SVGBackend::with_string(svg, FIGURE_SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let body = root.titled(title, ("sans-serif", 30))?;
    let (legend_area, grid) = body.split_vertically(LEGEND_HEIGHT);
    // Panel (a) holds every run plus the command: use it for the legend.
    draw_legend(&legend_area, &panels[0].curves)?;
    for (area, panel) in grid.split_evenly((2, 2)).iter().zip(panels) {
        draw_panel(area, panel)?;
    }
    root.present()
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
mod tests;
