//! CSV export of a recorded [`TimeSeries`].
//!
//! Values are written with Rust's `{}` formatting of `f64`, which is the
//! shortest representation that parses back to the identical value (NaN and
//! infinities are written as `NaN`, `inf`, `-inf`, which `str::parse::<f64>`
//! accepts).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::experiment::time_series::TimeSeries;

/// Header line of the CSV written by [`write_csv`] (without line ending).
pub const CSV_HEADER: &str = "t_s,cmd_x_dps,cmd_y_dps,cmd_z_dps,rate_x_dps,rate_y_dps,rate_z_dps,\
effort_azimuth_nm,effort_roll_nm,effort_pitch_nm";

/// Errors from [`write_csv`]. Every variant names the output path.
#[derive(Debug, thiserror::Error)]
pub enum CsvError {
    /// The series' vectors do not all have the same length.
    #[error(
        "cannot write CSV {}: mismatched lengths (t_s {t_len}, command_dps {command_len}, \
         rate_dps {rate_len}, effort_nm {effort_len})",
        .path.display()
    )]
    LengthMismatch {
        /// Output path of the CSV file.
        path: PathBuf,
        /// Length of `t_s`.
        t_len: usize,
        /// Length of `command_dps`.
        command_len: usize,
        /// Length of `rate_dps`.
        rate_len: usize,
        /// Length of `effort_nm`.
        effort_len: usize,
    },
    /// Creating or writing the file failed.
    #[error("cannot write CSV {}: {source}", .path.display())]
    Io {
        /// Output path of the CSV file.
        path: PathBuf,
        /// Underlying I/O error.
        #[source]
        source: std::io::Error,
    },
}

/// Write `series` to `path` as CSV: the header [`CSV_HEADER`], then one line
/// per sample (`\n` line endings), values at full (round-trip) precision.
///
/// Header: `t_s,cmd_x_dps,cmd_y_dps,cmd_z_dps,rate_x_dps,rate_y_dps,rate_z_dps,effort_azimuth_nm,effort_roll_nm,effort_pitch_nm`.
///
/// An empty series produces a file holding only the header.
///
/// # Errors
///
/// [`CsvError::LengthMismatch`] (checked before the file is created) if the
/// four vectors differ in length; [`CsvError::Io`] if the file cannot be
/// created or written (the parent directory must exist).
pub fn write_csv(path: &Path, series: &TimeSeries) -> Result<(), CsvError> {
    let n = series.t_s.len();
    if series.command_dps.len() != n || series.rate_dps.len() != n || series.effort_nm.len() != n {
        return Err(CsvError::LengthMismatch {
            path: path.to_path_buf(),
            t_len: n,
            command_len: series.command_dps.len(),
            rate_len: series.rate_dps.len(),
            effort_len: series.effort_nm.len(),
        });
    }
    write_rows(path, series).map_err(|source| CsvError::Io { path: path.to_path_buf(), source })?;
    log::info!("wrote {n} samples to {}", path.display());
    Ok(())
}

/// Write header and rows of a length-checked series.
fn write_rows(path: &Path, series: &TimeSeries) -> std::io::Result<()> {
    let mut w = BufWriter::new(File::create(path)?);
    writeln!(w, "{CSV_HEADER}")?;
    let rows = series.t_s.iter().zip(&series.command_dps).zip(&series.rate_dps).zip(&series.effort_nm);
    for (((t, c), r), e) in rows {
        writeln!(w, "{t},{},{},{},{},{},{},{},{},{}", c[0], c[1], c[2], r[0], r[1], r[2], e[0], e[1], e[2])?;
    }
    w.flush()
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
                "gimbal_fsmc_csv_{tag}_{}_{}",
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

    fn series(n: usize) -> TimeSeries {
        let mut s = TimeSeries::default();
        for k in 0..n {
            let t = k as f64 * 0.001;
            let v = |j: f64| (t * 1.234_567_891 + j).sin() * 10f64.powi(k as i32 % 7 - 3);
            s.t_s.push(t);
            s.command_dps.push([v(0.0), v(1.0), v(2.0)]);
            s.rate_dps.push([v(3.0), 1.0 / 3.0, -v(5.0)]);
            s.effort_nm.push([v(6.0) * 1e-12, f64::MIN_POSITIVE, 1e300]);
        }
        s
    }

    fn parse(line: &str) -> Vec<f64> {
        line.split(',').map(|f| f.parse().unwrap()).collect()
    }

    #[test]
    fn writes_header_and_round_trips_values() {
        let dir = TempDir::new("ok");
        let path = dir.0.join("run.csv");
        let s = series(257);
        write_csv(&path, &s).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), s.t_s.len() + 1);
        assert_eq!(
            lines[0],
            "t_s,cmd_x_dps,cmd_y_dps,cmd_z_dps,rate_x_dps,rate_y_dps,rate_z_dps,\
             effort_azimuth_nm,effort_roll_nm,effort_pitch_nm"
        );
        assert!(text.ends_with('\n'));
        for (k, line) in lines[1..].iter().enumerate() {
            let values = parse(line);
            let mut expected = vec![s.t_s[k]];
            expected.extend(s.command_dps[k]);
            expected.extend(s.rate_dps[k]);
            expected.extend(s.effort_nm[k]);
            // Bitwise equality: full precision.
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&values), bits(&expected), "line {}", k + 1);
        }
    }

    #[test]
    fn non_finite_values_parse_back() {
        let dir = TempDir::new("nan");
        let path = dir.0.join("nan.csv");
        let mut s = series(2);
        s.rate_dps[1] = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
        write_csv(&path, &s).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let values = parse(text.lines().nth(2).unwrap());
        assert!(values[4].is_nan());
        assert_eq!(values[5], f64::INFINITY);
        assert_eq!(values[6], f64::NEG_INFINITY);
    }

    #[test]
    fn empty_series_writes_header_only() {
        let dir = TempDir::new("empty");
        let path = dir.0.join("empty.csv");
        write_csv(&path, &TimeSeries::default()).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text, format!("{CSV_HEADER}\n"));
    }

    #[test]
    fn mismatched_lengths_are_rejected() {
        let dir = TempDir::new("mismatch");
        let path = dir.0.join("bad.csv");
        let mut s = series(10);
        s.effort_nm.pop();
        let err = write_csv(&path, &s).unwrap_err();
        assert!(
            matches!(err, CsvError::LengthMismatch { t_len: 10, command_len: 10, rate_len: 10, effort_len: 9, .. }),
            "{err:?}"
        );
        assert!(err.to_string().contains("bad.csv"));
        assert!(!path.exists());
    }

    #[test]
    fn unwritable_path_gives_io_error_naming_path() {
        let dir = TempDir::new("io");
        let path = dir.0.join("missing_dir").join("run.csv");
        let err = write_csv(&path, &series(3)).unwrap_err();
        assert!(matches!(err, CsvError::Io { .. }), "{err:?}");
        assert!(err.to_string().contains("missing_dir"));
    }
}
