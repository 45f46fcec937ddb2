//! The isolation figure: isolation degree over frequency per payload axis.

use std::path::Path;

use plotters::prelude::*;

use super::{AXIS_NAMES, DrawError, PlotError, RUN_COLOURS, Y_TICKS, draw_panel_legend, name_series, write_svg};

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
    render_isolation(&mut svg, title, curves).map_err(|source| PlotError::Draw { path: path.to_path_buf(), source })?;
    write_svg(path, svg)
}

fn render_isolation(svg: &mut String, title: &str, curves: &[IsolationCurve]) -> Result<(), DrawError> {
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
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 18))?;
    let areas = root.split_evenly((1, 3));
    for (axis, area) in areas.iter().enumerate() {
        let mut chart = ChartBuilder::on(area)
            .caption(format!("payload {} ({})", ["x", "y", "z"][axis], AXIS_NAMES[axis]), ("sans-serif", 15))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(48)
            .build_cartesian_2d(x0..x1, y0..y1)?;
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
            .draw()?;
        chart.draw_series(std::iter::once(PathElement::new(vec![(x0, 0.0), (x1, 0.0)], BLACK.mix(0.4))))?;
        for (k, c) in curves.iter().enumerate() {
            let colour = RUN_COLOURS[k % RUN_COLOURS.len()];
            let pts: Vec<(f64, f64)> =
                c.points.iter().filter(|(f, d)| finite(f, d)).map(|(f, d)| (f.log10(), d[axis])).collect();
            let series = chart.draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))?;
            if axis == 0 {
                name_series(series, &c.label, colour);
            }
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, colour.filled())))?;
        }
        if axis == 0 {
            draw_panel_legend(&mut chart, SeriesLabelPosition::LowerRight)?;
        }
    }
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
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
