//! Results on disk: `cycle.csv` (one row per communication step) and the plots engineers
//! look at (secondary motion, forces, friction, film thickness over crank angle).

pub mod field_map;
pub mod plots;

pub use field_map::{write_node_map, write_pressure_map, NodeField};
pub use plots::{plot_cycle, PlotError};

use crate::model::variables::{self, OutputId};
use crate::model::{Inputs, Outputs};
use std::io::Write;
use std::path::Path;

/// One communication point of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Simulation time [s].
    pub time_s: f64,
    /// Inputs set at `time_s`: held over the step that starts here.
    pub inputs: Inputs,
    /// Outputs at `time_s`, read after setting `inputs` (those with direct
    /// feedthrough follow them).
    pub outputs: Outputs,
}

/// Start of the 720° cycle that contains the first sample [deg]: plots and CSV show the
/// crank angle within the cycle, 0..720 (firing TDC at 360).
pub fn cycle_start_deg(samples: &[Sample]) -> f64 {
    samples.first().map_or(0.0, cycle_start_deg_of)
}

/// [`cycle_start_deg`] of a cycle whose first sample is `first` [deg].
pub fn cycle_start_deg_of(first: &Sample) -> f64 {
    720.0 * (first.outputs.crank_angle_rad.to_degrees() / 720.0 + 1e-9).floor()
}

/// Writes `cycle.csv`: time, crank angle within the cycle in degrees, both inputs and every output, SI units.
pub fn write_cycle_csv(path: &Path, samples: &[Sample]) -> std::io::Result<()> {
    let mut csv = CycleCsv::new(samples.first().map_or(0.0, cycle_start_deg_of));
    for s in samples {
        csv.push(s);
    }
    std::fs::write(path, csv.into_bytes())
}

/// [`write_cycle_csv`]'s bytes, built a row at a time (so that rows can be formatted as
/// a run records them).
pub struct CycleCsv {
    bytes: Vec<u8>,
    outputs: Vec<OutputId>,
    cycle_start_deg: f64,
}

impl CycleCsv {
    /// The header; the rows to come show the crank angle from `cycle_start_deg` (as
    /// [`cycle_start_deg`] of the cycle's samples).
    pub fn new(cycle_start_deg: f64) -> Self {
        let mut csv = CycleCsv {
            // About 470 bytes a row, 1441 rows at the default step.
            bytes: Vec::with_capacity(1 << 20),
            outputs: variables::outputs().map(|(_, _, id)| id).collect(),
            cycle_start_deg,
        };
        // Writing to a Vec cannot fail.
        let _ = csv.write_header();
        csv
    }

    fn write_header(&mut self) -> std::io::Result<()> {
        let f = &mut self.bytes;
        write!(f, "time_s,crankAngle_deg,crankSpeed,gasForce")?;
        for (name, _, _) in variables::outputs() {
            write!(f, ",{name}")?;
        }
        writeln!(f)
    }

    /// Appends the row of `s`.
    pub fn push(&mut self, s: &Sample) {
        // Writing to a Vec cannot fail.
        let _ = self.write_row(s);
    }

    fn write_row(&mut self, s: &Sample) -> std::io::Result<()> {
        let mut digits = zmij::Buffer::new();
        let f = &mut self.bytes;
        push_lower_exp(f, s.time_s, &mut digits);
        write!(
            f,
            ",{:.6},",
            (s.outputs.crank_angle_rad.to_degrees() - self.cycle_start_deg).max(0.0)
        )?;
        push_lower_exp(f, s.inputs.crank_speed_rad_s, &mut digits);
        f.push(b',');
        push_lower_exp(f, s.inputs.gas_force_n, &mut digits);
        for id in &self.outputs {
            f.push(b',');
            push_lower_exp(f, s.outputs.get(*id), &mut digits);
        }
        f.push(b'\n');
        Ok(())
    }

    /// The file's bytes.
    pub fn into_bytes(self) -> Vec<u8> {
        self.bytes
    }
}

/// Appends `v` exactly as `format!("{v:e}")` prints it (the shortest digits that read back
/// as `v`, as d.ddd…e±x), from zmij's shortest digits where they must be the same: about a
/// third of the instructions of `core::fmt`'s, which were most of formatting `cycle.csv`
/// (session 21). Both give the shortest decimal that reads back as `v` and, of those,
/// the closest to `v`; they can differ only where two are equally close (zmij rounds the
/// tie to even, `core::fmt` up) or one lies on the rounding interval's edge, and either
/// needs `v`, or the midpoint between `v` and a neighbour, to be exactly a decimal of at
/// most 18 significant digits. `v` = m·2⁻ᵏ with m odd is exactly m·5ᵏ/10ᵏ, whose
/// significant digits are those of m·5ᵏ: with at least 19 of them (so its midpoints, with
/// k + 1, too) no such case exists, and the rest (integers, values with few fraction bits,
/// not finite) go to `core::fmt`. Test `lower_exp_is_cores`.
fn push_lower_exp(out: &mut Vec<u8>, v: f64, buffer: &mut zmij::Buffer) {
    if v == 0.0 {
        out.extend_from_slice(if v.is_sign_negative() {
            b"-0e0"
        } else {
            b"0e0"
        });
        return;
    }
    if !(v.is_finite() && has_19_significant_digits(v)) {
        // Writing to a Vec cannot fail.
        let _ = write!(out, "{v:e}");
        return;
    }
    let text = buffer.format_finite(v).as_bytes();
    let (negative, text) = match text.split_first() {
        Some((b'-', rest)) => (true, rest),
        _ => (false, text),
    };
    // zmij prints "123.456", "0.001" or "1.5e-7": the digits, where the point is, and the
    // exponent.
    let (mantissa, mut exponent) = match text.iter().position(|&c| c == b'e' || c == b'E') {
        Some(i) => (&text[..i], parse_exponent(&text[i + 1..])),
        None => (text, 0),
    };
    let mut digits = [0u8; 32];
    let (mut count, mut before_point) = (0, mantissa.len());
    for (i, &c) in mantissa.iter().enumerate() {
        if c == b'.' {
            before_point = i;
        } else if count < digits.len() {
            digits[count] = c;
            count += 1;
        }
    }
    let digits = &digits[..count];
    if negative {
        out.push(b'-');
    }
    let Some(first) = digits.iter().position(|&c| c != b'0') else {
        out.extend_from_slice(b"0e0");
        return;
    };
    let last = digits.iter().rposition(|&c| c != b'0').unwrap_or(first);
    exponent += before_point as i32 - 1 - first as i32;
    out.push(digits[first]);
    if last > first {
        out.push(b'.');
        out.extend_from_slice(&digits[first + 1..=last]);
    }
    out.push(b'e');
    if exponent < 0 {
        out.push(b'-');
    }
    let e = exponent.unsigned_abs();
    if e >= 100 {
        out.push(b'0' + (e / 100) as u8);
    }
    if e >= 10 {
        out.push(b'0' + (e / 10 % 10) as u8);
    }
    out.push(b'0' + (e % 10) as u8);
}

/// Whether finite `v`'s exact decimal expansion has at least 19 significant digits:
/// v = m·2⁻ᵏ (m odd, k > 0) and log₁₀(m·5ᵏ) ≥ 18, from a lower bound of log₁₀ m.
fn has_19_significant_digits(v: f64) -> bool {
    let bits = v.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i64;
    let fraction = bits & ((1 << 52) - 1);
    let (mut m, mut e2) = if biased == 0 {
        (fraction, -1074)
    } else {
        (fraction | (1 << 52), biased - 1075)
    };
    if m == 0 {
        return false;
    }
    let tz = m.trailing_zeros();
    m >>= tz;
    e2 += i64::from(tz);
    if e2 >= 0 {
        return false;
    }
    let log2_m_floor = f64::from(63 - m.leading_zeros());
    let k = (-e2) as f64;
    // log₁₀ 5
    const LOG10_5: f64 = 0.698_970_004_336_018_8;
    log2_m_floor * std::f64::consts::LOG10_2 + k * LOG10_5 >= 18.001
}

/// An exponent as zmij prints it ("-7", "22", "+5").
fn parse_exponent(text: &[u8]) -> i32 {
    let (sign, digits) = match text.split_first() {
        Some((b'-', rest)) => (-1, rest),
        Some((b'+', rest)) => (1, rest),
        _ => (1, text),
    };
    sign * digits
        .iter()
        .fold(0i32, |e, &c| e * 10 + i32::from(c.wrapping_sub(b'0')))
}

#[cfg(test)]
mod tests {
    use super::push_lower_exp;

    fn check(v: f64, buffer: &mut zmij::Buffer) {
        let mut out = Vec::new();
        push_lower_exp(&mut out, v, buffer);
        assert_eq!(
            std::str::from_utf8(&out).unwrap(),
            format!("{v:e}"),
            "bits {:#018x}",
            v.to_bits()
        );
    }

    #[test]
    fn lower_exp_is_cores() {
        let mut buffer = zmij::Buffer::new();
        for v in [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.1,
            0.5,
            123.456,
            1e22,
            1e23,
            1.5e-7,
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            5e-324,
            -5e-324,
            f64::from_bits(0x000f_ffff_ffff_ffff),
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ] {
            check(v, &mut buffer);
        }
        // Every power of ten and its neighbours, and integers.
        for e in -324..=308 {
            let v: f64 = format!("1e{e}").parse().unwrap();
            for w in [v, v.next_up(), v.next_down(), 2.0 * v, 5.0 * v, 9.999 * v] {
                check(w, &mut buffer);
                check(-w, &mut buffer);
            }
        }
        for i in 0..10_000 {
            check(f64::from(i), &mut buffer);
        }
        // Random bit patterns (a fixed xorshift sequence), over the whole range.
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..300_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            check(f64::from_bits(x), &mut buffer);
        }
        // The tie that differs (exact value 1658206780088562.25: zmij's 17 digits end in
        // 2, core's in 3) takes core's path.
        check(f64::from_bits(0x4317_9085_685d_83c9), &mut buffer);
        assert!(!super::has_19_significant_digits(f64::from_bits(
            0x4317_9085_685d_83c9
        )));
        // And values as a run writes them, most of which take zmij's (83 % of a
        // reference cycle's cycle.csv; 13 % are zeros, written directly, and 4 % whole
        // numbers or few fraction bits, which keep core::fmt).
        let mut fast = 0;
        for i in 0..20_000 {
            let v = (i as f64 * 0.37 - 3000.0) * 1e-6;
            for w in [v, v * 1e9, v.sin() * 7e3] {
                check(w, &mut buffer);
                fast += usize::from(super::has_19_significant_digits(w));
            }
        }
        assert!(fast > 48_000, "{fast} of 60000 on the fast path");
    }
}
