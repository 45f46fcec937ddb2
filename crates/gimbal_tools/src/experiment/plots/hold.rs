//! The hold figure: the payload-rate RMS over time (0.1 s windows) per
//! payload axis, one curve per run (e.g. the flight profile with and
//! without feed-forward).

use std::path::Path;

use plotters::prelude::*;

use super::{AXIS_NAMES, DrawError, PlotError, RUN_COLOURS, draw_panel_legend, name_series, write_svg};

/// One curve of the hold figure.
#[derive(Debug, Clone, PartialEq)]
pub struct HoldCurve {
    /// Legend label.
    pub label: String,
    /// (time, s; payload-rate RMS x, y, z over the window ending then, °/s).
    pub points: Vec<(f64, [f64; 3])>,
}

/// Draws one panel per payload axis: the windowed payload-rate RMS over
/// time, on a logarithmic axis, one curve per run.
///
/// # Errors
/// [`PlotError::NoRuns`] without points; [`PlotError::Draw`] /
/// [`PlotError::Io`] if rendering or writing fails.
pub fn write_hold_svg(path: &Path, title: &str, curves: &[HoldCurve]) -> Result<(), PlotError> {
    if !curves.iter().any(|c| c.points.iter().any(|(t, v)| t.is_finite() && v.iter().all(|x| *x > 0.0))) {
        return Err(PlotError::NoRuns { path: path.to_path_buf() });
    }
    let mut svg = String::new();
    render(&mut svg, title, curves).map_err(|source| PlotError::Draw { path: path.to_path_buf(), source })?;
    write_svg(path, svg)
}

fn render(svg: &mut String, title: &str, curves: &[HoldCurve]) -> Result<(), DrawError> {
    let ok = |v: f64| v.is_finite() && v > 0.0;
    let (mut t1, mut y0, mut y1) = (0.0_f64, f64::INFINITY, f64::NEG_INFINITY);
    for (t, v) in curves.iter().flat_map(|c| c.points.iter()) {
        t1 = t1.max(*t);
        for x in v.iter().copied().filter(|x| ok(*x)) {
            y0 = y0.min(x.log10());
            y1 = y1.max(x.log10());
        }
    }
    let (y0, y1) = (y0.floor(), y1.ceil().max(y0.floor() + 1.0));
    let root = SVGBackend::with_string(svg, (1200, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 18))?;
    for (axis, area) in root.split_evenly((1, 3)).iter().enumerate() {
        let mut chart = ChartBuilder::on(area)
            .caption(format!("payload {} ({})", ["x", "y", "z"][axis], AXIS_NAMES[axis]), ("sans-serif", 15))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(52)
            .build_cartesian_2d(0.0..t1, y0..y1)?;
        chart
            .configure_mesh()
            .y_labels(((y1 - y0) as usize) + 1)
            .y_label_formatter(&|v| format!("{}", 10f64.powf(*v)))
            .x_desc("time, s")
            .y_desc("payload rate RMS (0.1 s), deg/s")
            .draw()?;
        for (k, c) in curves.iter().enumerate() {
            let colour = RUN_COLOURS[k % RUN_COLOURS.len()];
            let pts: Vec<(f64, f64)> =
                c.points.iter().filter(|(_, v)| ok(v[axis])).map(|(t, v)| (*t, v[axis].log10())).collect();
            let series = chart.draw_series(LineSeries::new(pts, colour.stroke_width(1)))?;
            if axis == 0 {
                name_series(series, &c.label, colour);
            }
        }
        if axis == 0 {
            draw_panel_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        }
    }
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hold_figure_has_three_panels_and_every_curve() {
        let dir = std::env::temp_dir().join(format!("hold_plot_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("hold.svg");
        let curve = |label: &str, k: f64| HoldCurve {
            label: label.into(),
            points: (1..100).map(|i| (0.1 * f64::from(i), [0.1 * k, 0.05 * k, 0.2 * k])).collect(),
        };
        write_hold_svg(&p, "hold", &[curve("FSMC", 1.0), curve("PI, friction", 0.3)]).unwrap();
        let s = std::fs::read_to_string(&p).unwrap();
        assert!(s.contains("payload x") && s.contains("payload z") && s.contains("PI, friction"));
        let empty = HoldCurve { label: "x".into(), points: vec![] };
        assert!(matches!(write_hold_svg(&p, "t", &[empty]), Err(PlotError::NoRuns { .. })));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
