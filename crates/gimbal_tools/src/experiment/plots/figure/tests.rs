use super::*;
use std::path::PathBuf;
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
