//! Maps of the film on both skirt arcs (PNG): the thrust arc on the left, the
//! anti-thrust arc on the right, circumferential angle across, depth below the skirt top
//! down, one nodal field in colour (film pressure, film thickness or the elastic
//! deflection; [`NodeField`]).

use super::plots::PlotError;
use crate::lubrication::FilmNode;
use plotters::prelude::*;
use std::path::Path;

/// Sequential colours of a value in [0, 1]: dark blue → cyan → yellow → red.
const SEQUENTIAL: [(f64, (f64, f64, f64)); 5] = [
    (0.0, (20.0, 20.0, 90.0)),
    (0.25, (30.0, 110.0, 200.0)),
    (0.5, (60.0, 200.0, 190.0)),
    (0.75, (240.0, 220.0, 60.0)),
    (1.0, (200.0, 30.0, 30.0)),
];

/// Diverging colours of a value in [0, 1] about ½: blue → white → red.
const DIVERGING: [(f64, (f64, f64, f64)); 5] = [
    (0.0, (30.0, 60.0, 160.0)),
    (0.25, (120.0, 160.0, 220.0)),
    (0.5, (250.0, 250.0, 250.0)),
    (0.75, (235.0, 140.0, 110.0)),
    (1.0, (180.0, 20.0, 30.0)),
];

/// Colour of a value in [0, 1] on the scale `stops`.
fn colour_on(stops: &[(f64, (f64, f64, f64))], x: f64) -> RGBColor {
    let x = x.clamp(0.0, 1.0);
    for w in stops.windows(2) {
        let ((x0, c0), (x1, c1)) = (w[0], w[1]);
        if x <= x1 {
            let f = if x1 > x0 { (x - x0) / (x1 - x0) } else { 0.0 };
            let mix = |a: f64, b: f64| (a + f * (b - a)).round() as u8;
            return RGBColor(mix(c0.0, c1.0), mix(c0.1, c1.1), mix(c0.2, c1.2));
        }
    }
    stops.last().map_or(RGBColor(0, 0, 0), |&(_, c)| {
        RGBColor(c.0 as u8, c.1 as u8, c.2 as u8)
    })
}

/// Cell edges around sorted unique coordinates (midpoints, ends extended by half a cell).
fn edges(mut values: Vec<f64>) -> (Vec<f64>, Vec<f64>) {
    values.sort_by(|a, b| a.total_cmp(b));
    values.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    let n = values.len();
    let mut e = Vec::with_capacity(n + 1);
    if n == 1 {
        return (values.clone(), vec![values[0] - 0.5, values[0] + 0.5]);
    }
    e.push(values[0] - 0.5 * (values[1] - values[0]));
    for w in values.windows(2) {
        e.push(0.5 * (w[0] + w[1]));
    }
    e.push(values[n - 1] + 0.5 * (values[n - 1] - values[n - 2]));
    (values, e)
}

/// The nodal field a map shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeField {
    /// Film pressure [MPa], colour scale from 0.
    Pressure,
    /// Film thickness with the elastic deflection [µm].
    FilmThickness,
    /// Elastic deflection, positive toward the piston axis (opens the film) [µm].
    Deflection,
    /// Film fraction θ of the mass-conserving film [1].
    FilmFraction,
}

impl NodeField {
    /// The field at `n` in plot units.
    pub fn value(self, n: &FilmNode) -> f64 {
        match self {
            Self::Pressure => n.pressure_pa * 1e-6,
            Self::FilmThickness => n.film_thickness_m * 1e6,
            Self::Deflection => n.deflection_m * 1e6,
            Self::FilmFraction => n.film_fraction,
        }
    }

    /// The colour scale: diverging about 0 for the deflection (its range is symmetric),
    /// sequential otherwise.
    fn stops(self) -> &'static [(f64, (f64, f64, f64))] {
        match self {
            Self::Deflection => &DIVERGING,
            Self::Pressure | Self::FilmThickness | Self::FilmFraction => &SEQUENTIAL,
        }
    }

    /// Colour-bar label with unit.
    pub fn label(self) -> &'static str {
        match self {
            Self::Pressure => "film pressure [MPa]",
            Self::FilmThickness => "film thickness [um]",
            Self::Deflection => "deflection, + opens the film [um]",
            Self::FilmFraction => "film fraction theta [-]",
        }
    }

    /// Colour range of `nodes`: pressure from 0 to the largest value, film thickness from
    /// the smallest to the largest, deflection symmetric about 0 (±the largest |δ|).
    pub fn range(self, nodes: &[FilmNode]) -> (f64, f64) {
        let (lo, hi) = nodes
            .iter()
            .map(|n| self.value(n))
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        if !lo.is_finite() {
            return (0.0, 1.0);
        }
        // A uniform field (a rigid skirt's deflection, an unloaded film) still gets a bar.
        match self {
            Self::Pressure => (lo.min(0.0), hi.max(lo.min(0.0) + 1e-6)),
            Self::FilmThickness => (lo, hi.max(lo + 1e-3)),
            // θ on its whole range, so that maps at different instants compare
            Self::FilmFraction => (0.0, 1.0),
            Self::Deflection => {
                let m = lo.abs().max(hi.abs()).max(1e-3);
                (-m, m)
            }
        }
    }
}

/// Writes the film-pressure map of `nodes` (from `PistonModel::film_field`) to `path`.
pub fn write_pressure_map(path: &Path, title: &str, nodes: &[FilmNode]) -> Result<(), PlotError> {
    write_node_map(path, title, nodes, NodeField::Pressure, None)
}

/// Writes the map of `field` over `nodes` (from `PistonModel::film_field`) to `path`,
/// coloured over `range` (plot units; None: [`NodeField::range`] of `nodes`, so two maps
/// can share one scale when given the same range).
pub fn write_node_map(
    path: &Path,
    title: &str,
    nodes: &[FilmNode],
    field: NodeField,
    range: Option<(f64, f64)>,
) -> Result<(), PlotError> {
    let err = |reason: String| PlotError {
        path: path.display().to_string(),
        reason,
    };
    let (lo, hi) = range.unwrap_or_else(|| field.range(nodes));
    if !(lo.is_finite() && hi.is_finite() && hi > lo) {
        return Err(err(format!(
            "colour range {lo}..{hi} is empty or not finite"
        )));
    }
    let scaled = |v: f64| (v - lo) / (hi - lo);
    super::plots::draw_png(path, (1200, 560), |root| {
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (main, bar) = root.split_horizontally(1080);
        let main = main
            .titled(title, ("sans-serif", 22))
            .map_err(|e| e.to_string())?;
        let panels = main.split_evenly((1, 2));
        for (arc, area) in panels.iter().enumerate() {
            let arc_nodes: Vec<&FilmNode> = nodes.iter().filter(|n| n.arc == arc).collect();
            if arc_nodes.is_empty() {
                continue;
            }
            let (alphas, ae) = edges(arc_nodes.iter().map(|n| n.alpha_rad.to_degrees()).collect());
            let (ys, ye) = edges(arc_nodes.iter().map(|n| n.y_m * 1e3).collect());
            let (x0, x1) = (ae[0], ae[ae.len() - 1]);
            let (y0, y1) = (ye[0], ye[ye.len() - 1]);
            let name = if arc == 0 {
                "thrust arc"
            } else {
                "anti-thrust arc"
            };
            let mut chart = ChartBuilder::on(area)
                .caption(name, ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d(x0..x1, y1..y0)
                .map_err(|e| e.to_string())?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc("angle from +x [deg]")
                .y_desc("depth below skirt top [mm]")
                .draw()
                .map_err(|e| e.to_string())?;
            let locate =
                |v: f64, grid: &[f64]| grid.iter().position(|g| (g - v).abs() < 1e-9).unwrap_or(0);
            chart
                .draw_series(arc_nodes.iter().map(|n| {
                    let i = locate(n.alpha_rad.to_degrees(), &alphas);
                    let j = locate(n.y_m * 1e3, &ys);
                    let c = colour_on(field.stops(), scaled(field.value(n)));
                    Rectangle::new([(ae[i], ye[j]), (ae[i + 1], ye[j + 1])], c.filled())
                }))
                .map_err(|e| e.to_string())?;
        }
        // Colour bar.
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(60)
            .margin_bottom(50)
            .margin_right(10)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..1.0, lo..hi)
            .map_err(|e| e.to_string())?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 14))
            .y_labels(6)
            .y_desc(field.label())
            .draw()
            .map_err(|e| e.to_string())?;
        let steps = 64;
        cb.draw_series((0..steps).map(|k| {
            let a = k as f64 / steps as f64;
            let b = (k + 1) as f64 / steps as f64;
            Rectangle::new(
                [(0.0, lo + a * (hi - lo)), (1.0, lo + b * (hi - lo))],
                colour_on(field.stops(), a + 0.5 / steps as f64).filled(),
            )
        }))
        .map_err(|e| e.to_string())?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Nodes of a 5 × 4 grid on each arc with a pressure bump, a film and a deflection.
    fn nodes() -> Vec<FilmNode> {
        let mut out = Vec::new();
        for arc in 0..2 {
            for j in 0..4 {
                for i in 0..5 {
                    let alpha = arc as f64 * std::f64::consts::PI + (i as f64 - 2.0) * 0.5;
                    let y = j as f64 * 0.02;
                    out.push(FilmNode {
                        arc,
                        alpha_rad: alpha,
                        y_m: y,
                        pressure_pa: if arc == 0 { 1e6 * (i * j) as f64 } else { 0.0 },
                        contact_pressure_pa: 0.0,
                        film_thickness_m: 30e-6 + 1e-6 * (i + j) as f64,
                        deflection_m: 1e-6 * (j * j) as f64,
                        film_fraction: 0.2 * i as f64 + 0.1,
                    });
                }
            }
        }
        out
    }

    fn assert_png(path: &Path) {
        let bytes = std::fs::read(path).unwrap();
        assert!(
            bytes.len() > 1000,
            "{} is {} bytes",
            path.display(),
            bytes.len()
        );
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", path.display());
    }

    #[test]
    fn maps_of_every_field_are_written_as_png() {
        let dir = std::env::temp_dir().join(format!("piston-field-map-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let n = nodes();
        let p = dir.join("pressure_map.png");
        write_pressure_map(&p, "pressure", &n).unwrap();
        assert_png(&p);
        for (field, name) in [
            (NodeField::FilmThickness, "film_thickness_map.png"),
            (NodeField::Deflection, "deflection_map.png"),
            (NodeField::FilmFraction, "film_fraction_map.png"),
        ] {
            let p = dir.join(name);
            write_node_map(&p, name, &n, field, None).unwrap();
            assert_png(&p);
        }
        // A shared scale, and a uniform field (a rigid skirt's zero deflection).
        let p = dir.join("shared.png");
        write_node_map(
            &p,
            "shared",
            &n,
            NodeField::FilmThickness,
            Some((20.0, 60.0)),
        )
        .unwrap();
        assert_png(&p);
        let rigid: Vec<FilmNode> = n
            .iter()
            .map(|x| FilmNode {
                deflection_m: 0.0,
                ..*x
            })
            .collect();
        assert_eq!(NodeField::Deflection.range(&rigid), (-1e-3, 1e-3));
        let e = write_node_map(&p, "empty", &n, NodeField::Pressure, Some((1.0, 1.0)));
        assert!(e.is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn ranges_follow_the_field() {
        let n = nodes();
        assert_eq!(NodeField::Pressure.range(&n), (0.0, 12.0));
        let (lo, hi) = NodeField::FilmThickness.range(&n);
        assert!(
            (lo - 30.0).abs() < 1e-9 && (hi - 37.0).abs() < 1e-9,
            "{lo} {hi}"
        );
        let (lo, hi) = NodeField::Deflection.range(&n);
        assert!(
            (lo + 9.0).abs() < 1e-9 && (hi - 9.0).abs() < 1e-9,
            "{lo} {hi}"
        );
    }
}
