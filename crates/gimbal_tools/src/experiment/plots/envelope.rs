//! The envelope heat map: payload-rate RMS per held pose.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{DrawError, PlotError, write_svg};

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
    render_heat(&mut svg, title, panels).map_err(|source| PlotError::Draw { path: path.to_path_buf(), source })?;
    write_svg(path, svg)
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

fn render_heat(svg: &mut String, title: &str, panels: &[(&str, Vec<HeatCell>)]) -> Result<(), DrawError> {
    let width = 520 * panels.len().max(1) as u32;
    let root = SVGBackend::with_string(svg, (width, 330)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 18))?;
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
            .build_cartesian_2d(0.0..pitches.len() as f64, 0.0..rolls.len() as f64)?;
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
            .draw()?;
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
            chart.draw_series(std::iter::once(Rectangle::new([(x0, y0), (x0 + 1.0, y0 + 1.0)], fill.filled())))?;
            let text_colour = if c.rms_dps.is_none() { WHITE } else { BLACK };
            let style = ("sans-serif", 11).into_font().color(&text_colour).pos(Pos::new(HPos::Center, VPos::Center));
            chart.draw_series(std::iter::once(Text::new(label, (x0 + 0.5, y0 + 0.5), style)))?;
        }
    }
    root.present()?;
    Ok(())
}
