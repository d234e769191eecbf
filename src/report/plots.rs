//! PNG line charts over crank angle (plotters, bitmap backend).

use super::Sample;
use plotters::prelude::*;
use std::path::Path;
use thiserror::Error;

/// Why a plot could not be written.
#[derive(Debug, Error)]
#[error("plot '{path}': {reason}")]
pub struct PlotError {
    /// File being written.
    pub path: String,
    /// What went wrong.
    pub reason: String,
}

/// One curve: legend label and (x, y) points.
pub struct Series<'a> {
    /// Legend label.
    pub label: &'a str,
    /// Points in plot units.
    pub points: Vec<(f64, f64)>,
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

fn bounds(series: &[Series]) -> ((f64, f64), (f64, f64)) {
    let mut x = (f64::INFINITY, f64::NEG_INFINITY);
    let mut y = (f64::INFINITY, f64::NEG_INFINITY);
    for s in series {
        for &(a, b) in &s.points {
            if a.is_finite() && b.is_finite() {
                x = (x.0.min(a), x.1.max(a));
                y = (y.0.min(b), y.1.max(b));
            }
        }
    }
    if !x.0.is_finite() {
        x = (0.0, 1.0);
        y = (0.0, 1.0);
    }
    if x.1 - x.0 <= 0.0 {
        x.1 = x.0 + 1.0;
    }
    let pad = ((y.1 - y.0) * 0.05).max(1e-12 * y.1.abs().max(1.0));
    ((x.0, x.1), (y.0 - pad, y.1 + pad))
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let ((x0, x1), (y0, y1)) = bounds(series);
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_labels(9)
        .y_labels(8)
        .y_label_formatter(&|v| format_tick(*v))
        .x_label_formatter(&|v| format_tick(*v))
        .x_desc(x_label)
        .y_desc(y_label)
        .draw()
        .map_err(|e| e.to_string())?;
    for (i, s) in series.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        chart
            .draw_series(LineSeries::new(
                s.points
                    .iter()
                    .copied()
                    .filter(|p| p.0.is_finite() && p.1.is_finite()),
                color.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label(s.label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        if s.points.len() <= 40 {
            chart
                .draw_series(
                    s.points
                        .iter()
                        .filter(|p| p.0.is_finite() && p.1.is_finite())
                        .map(|&p| Circle::new(p, 4, color.filled())),
                )
                .map_err(|e| e.to_string())?;
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// Tick label with four significant digits.
fn format_tick(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let mag = v.abs().log10().floor();
    if !(-3.0..6.0).contains(&mag) {
        return format!("{v:.2e}");
    }
    let decimals = (3.0 - mag).max(0.0) as usize;
    format!("{v:.decimals$}")
}

/// One chart (or several stacked panels) written to a PNG file.
pub struct Panel<'a> {
    /// Panel title.
    pub title: &'a str,
    /// Y-axis label with unit.
    pub y_label: &'a str,
    /// Curves.
    pub series: Vec<Series<'a>>,
}

/// Loads the plots' font on this thread. plotters 0.3.7 loads the system font once per
/// thread, through fontconfig (about 10 ms on the reference machine), on its first text;
/// a thread that is going to draw can do it ahead, while other work runs.
pub fn load_fonts() {
    let _ = ("sans-serif", 22).into_font().box_size("0");
}

/// Draws with `draw` on an RGB bitmap of `size` pixels and writes it to `path` as PNG
/// ([`write_png`]).
pub(super) fn draw_png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend, plotters::coord::Shift>) -> Result<(), String>,
) -> Result<(), PlotError> {
    let err = |reason: String| PlotError {
        path: path.display().to_string(),
        reason,
    };
    let mut rgb = vec![0u8; 3 * size.0 as usize * size.1 as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        draw(&root).map_err(err)?;
        root.present().map_err(|e| err(e.to_string()))?;
    }
    write_png(path, &rgb, size).map_err(err)
}

/// Writes an RGB8 bitmap to `path` as PNG: image's encoder at its fast compression, as
/// plotters' own file backend uses it, but with the Paeth filter on every row instead of
/// the adaptive choice, which filters every row five times to keep the best. On
/// `piston simulate`'s seven plots that took 88 M of the encoding's instructions; Paeth
/// alone saves 56 M of the run's and makes each file 2.4–4.1 % larger (Sub made the seven
/// together 2.4×, Up 3.6× larger).
fn write_png(path: &Path, rgb: &[u8], size: (u32, u32)) -> Result<(), String> {
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    use image::ImageEncoder;
    let file = std::fs::File::create(path).map_err(|e| e.to_string())?;
    let mut out = std::io::BufWriter::new(file);
    PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Paeth)
        .write_image(rgb, size.0, size.1, image::ColorType::Rgb8)
        .map_err(|e| e.to_string())?;
    std::io::Write::flush(&mut out).map_err(|e| e.to_string())
}

/// Writes stacked panels sharing an x label to `path` (PNG, 1000 px wide).
pub fn write_panels(path: &Path, x_label: &str, panels: &[Panel]) -> Result<(), PlotError> {
    let height = 380 * panels.len().max(1) as u32;
    draw_png(path, (1000, height), |root| {
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let areas = root.split_evenly((panels.len().max(1), 1));
        for (area, p) in areas.iter().zip(panels) {
            draw_panel(area, p.title, x_label, p.y_label, &p.series)?;
        }
        Ok(())
    })
}

/// The files of [`plot_cycle`], in its order.
pub const CYCLE_PLOTS: [&str; 5] = [
    "eccentricity.png",
    "tilt.png",
    "side_force.png",
    "friction.png",
    "film_thickness.png",
];

/// The standard plots of a cycle into `dir`: eccentricity.png, tilt.png, side_force.png,
/// friction.png, film_thickness.png ([`CYCLE_PLOTS`]). Returns the files written.
pub fn plot_cycle(dir: &Path, samples: &[Sample]) -> Result<Vec<std::path::PathBuf>, PlotError> {
    (0..CYCLE_PLOTS.len())
        .map(|i| plot_cycle_file(dir, samples, i))
        .collect()
}

/// Plot `index` of [`CYCLE_PLOTS`] of a cycle into `dir` (each file alone, so that
/// threads can share the plots out). Returns the file written; an error for an `index`
/// past the list.
pub fn plot_cycle_file(
    dir: &Path,
    samples: &[Sample],
    index: usize,
) -> Result<std::path::PathBuf, PlotError> {
    let start = super::cycle_start_deg(samples);
    let deg = |s: &Sample| s.outputs.crank_angle_rad.to_degrees() - start;
    let curve = |label, f: &dyn Fn(&Sample) -> f64| Series {
        label,
        points: samples.iter().map(|s| (deg(s), f(s))).collect(),
    };
    let panels = match index {
        0 => vec![Panel {
            title: "Skirt eccentricities (+ toward major thrust)",
            y_label: "e [um]",
            series: vec![
                curve("e_top", &|s| s.outputs.eccentricity_top_m * 1e6),
                curve("e_bottom", &|s| s.outputs.eccentricity_bottom_m * 1e6),
            ],
        }],
        1 => vec![Panel {
            title: "Piston tilt",
            y_label: "tilt [mrad]",
            series: vec![curve("tilt", &|s| s.outputs.tilt_rad * 1e3)],
        }],
        2 => vec![Panel {
            title: "Skirt side force on the liner (+ toward major thrust)",
            y_label: "force [N]",
            series: vec![
                curve("sideForce", &|s| s.outputs.side_force_n),
                curve("contactForce", &|s| s.outputs.contact_force_n),
            ],
        }],
        3 => vec![
            Panel {
                title: "Skirt friction force on the piston (+ toward head)",
                y_label: "force [N]",
                series: vec![curve("frictionForce", &|s| s.outputs.friction_force_n)],
            },
            Panel {
                title: "Friction power loss",
                y_label: "power [W]",
                series: vec![curve("frictionPower", &|s| s.outputs.friction_power_w)],
            },
        ],
        4 => vec![Panel {
            title: "Minimum film thickness",
            y_label: "h_min [um]",
            series: vec![curve("minFilmThickness", &|s| {
                s.outputs.min_film_thickness_m * 1e6
            })],
        }],
        _ => {
            return Err(PlotError {
                path: dir.display().to_string(),
                reason: format!("no cycle plot {index} (there are {})", CYCLE_PLOTS.len()),
            })
        }
    };
    let path = dir.join(CYCLE_PLOTS[index]);
    write_panels(&path, "crank angle [deg] (firing TDC at 360)", &panels)?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The PNG holds exactly the drawn bitmap (lossless, whatever the filter), at its size.
    #[test]
    fn png_files_decode_to_the_drawn_pixels() {
        let dir = std::env::temp_dir().join(format!("piston_png_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("p.png");
        let size = (64u32, 40u32);
        let rgb: Vec<u8> = (0..3 * 64 * 40).map(|i| ((i * 37) % 251) as u8).collect();
        write_png(&path, &rgb, size).unwrap();
        let back = image::open(&path).unwrap().to_rgb8();
        assert_eq!(back.dimensions(), size);
        assert_eq!(back.as_raw(), &rgb);
        // A drawing through `draw_png`: white with one red pixel.
        draw_png(&path, size, |root| {
            root.fill(&WHITE).map_err(|e| e.to_string())?;
            root.draw_pixel((3, 2), &RED).map_err(|e| e.to_string())
        })
        .unwrap();
        let back = image::open(&path).unwrap().to_rgb8();
        assert_eq!(back.get_pixel(3, 2).0, [255, 0, 0]);
        assert_eq!(back.get_pixel(4, 2).0, [255, 255, 255]);
        // An unwritable path is an error naming it, not a panic.
        let bad = dir.join("missing").join("p.png");
        let e = draw_png(&bad, size, |_| Ok(())).unwrap_err();
        assert!(e.path.contains("missing"), "{e:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
