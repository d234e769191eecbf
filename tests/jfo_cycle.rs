//! The mass-conserving film (cavitationModel = 1) wired into the integrator, on the
//! reference engine cycle: mass balance on every accepted step and over the cycle, and
//! the accept hook's bookkeeping.

use piston_lubrication::gas::GasForce;
use piston_lubrication::lubrication::FilmSolver;
use piston_lubrication::multibody::{MechanismConfig, Multibody, StepInputs};
use piston_lubrication::params::Parameters;
use piston_lubrication::skirt::{SkirtError, SkirtForceModel, SkirtKinematics, SkirtLoad};
use std::f64::consts::PI;

/// Delegates to the film and checks the balance of every committed step.
struct Checked {
    film: FilmSolver,
    calls: u64,
    passes: u64,
    steps: u64,
    worst_step: f64,
    /// (inflow − outflow) Δt summed over the committed steps [m³].
    net_inflow_m3: f64,
    first_content_m3: Option<f64>,
    last_content_m3: f64,
    /// Largest |content_old(n+1) − content(n)| relative to the content.
    worst_handover: f64,
    min_content_m3: f64,
    /// Largest |∫p dA| of the step solves and largest difference between a step's
    /// solve (the integrator's load, rate form) and its commit (content form) [N].
    max_pressure_integral_n: f64,
    worst_split_n: f64,
    /// Largest |content of the commit − content of the step's solve| relative to the
    /// content.
    worst_split_content: f64,
}

impl Checked {
    fn note(&mut self) {
        self.calls += 1;
        if let Some(b) = self.film.last_balance() {
            self.passes += b.passes as u64;
        }
    }
}

impl SkirtForceModel for Checked {
    fn skirt_load(&mut self, k: &SkirtKinematics) -> Result<SkirtLoad, SkirtError> {
        let r = self.film.skirt_load(k);
        self.note();
        r
    }
    fn skirt_load_without_rates(&mut self, k: &SkirtKinematics) -> Result<SkirtLoad, SkirtError> {
        let r = self.film.skirt_load_without_rates(k);
        self.note();
        r
    }
    fn load_rate_derivatives(&mut self, k: &SkirtKinematics) -> Result<[[f64; 2]; 3], SkirtError> {
        self.film.load_rate_derivatives(k)
    }
    fn linearisation_load(&mut self, k: &SkirtKinematics) -> Result<Option<SkirtLoad>, SkirtError> {
        self.film.linearisation_load(k)
    }
    fn accept_step(&mut self, t: f64) -> Result<(), SkirtError> {
        let before = self.film.committed_balance();
        let step = self.film.last_balance();
        self.film.accept_step(t)?;
        let b = self.film.committed_balance().expect("mass-conserving film");
        if Some(b) == before {
            return Ok(()); // a rate-form solve at the committed time: nothing committed
        }
        if b.rate_form {
            // the initial point
            assert!(self.first_content_m3.is_none());
            self.first_content_m3 = Some(b.content_m3);
            self.last_content_m3 = b.content_m3;
            return Ok(());
        }
        self.steps += 1;
        let step = step.expect("a step solve before the commit");
        assert!(step.rate_form && !b.rate_form);
        assert_eq!(step.time_s, b.time_s);
        self.max_pressure_integral_n = self
            .max_pressure_integral_n
            .max(step.pressure_integral_n.abs());
        self.worst_split_n = self
            .worst_split_n
            .max((step.pressure_integral_n - b.pressure_integral_n).abs());
        self.worst_split_content = self
            .worst_split_content
            .max((step.content_m3 - b.content_m3).abs() / b.content_m3);
        let defect = b.defect_m3().abs() / b.content_m3;
        assert!(
            defect <= 1e-6,
            "step to t = {t}: inflow − outflow − Δcontent = {:e} m³ of {:e} m³",
            b.defect_m3(),
            b.content_m3
        );
        self.worst_step = self.worst_step.max(defect);
        let handover = (b.content_old_m3 - self.last_content_m3).abs() / b.content_m3;
        self.worst_handover = self.worst_handover.max(handover);
        self.net_inflow_m3 += b.dt_s * (b.inflow_m3_s - b.outflow_m3_s);
        self.last_content_m3 = b.content_m3;
        self.min_content_m3 = self.min_content_m3.min(b.content_m3);
        Ok(())
    }
}

fn reference_cycle(supply_m: f64) -> Checked {
    let p = Parameters {
        cavitation_model: 1.0,
        oil_supply_thickness: supply_m,
        ..Parameters::default()
    };
    p.validate().unwrap();
    let gas = GasForce::reference(&p);
    let cfg = MechanismConfig::from_parameters(&p);
    let w = 1680.0 * PI / 30.0;
    let mut mb = Multibody::new(cfg, 0.0, w).unwrap();
    let mut film = Checked {
        film: FilmSolver::new(&p).unwrap(),
        calls: 0,
        passes: 0,
        steps: 0,
        worst_step: 0.0,
        net_inflow_m3: 0.0,
        first_content_m3: None,
        last_content_m3: 0.0,
        worst_handover: 0.0,
        min_content_m3: f64::INFINITY,
        max_pressure_integral_n: 0.0,
        worst_split_n: 0.0,
        worst_split_content: 0.0,
    };
    let n = 1440;
    let dt = 4.0 * PI / n as f64 / w;
    for _ in 0..n {
        let g = gas.force_n(mb.state().theta_rad);
        let t = mb.time_s() + dt;
        mb.advance_to(t, StepInputs::held(w, g), &mut film).unwrap();
    }
    let st = mb.state();
    eprintln!(
        "supply {supply_m:e} m: {} accepted, {} rejected steps, {} film calls, {:.2} passes per call",
        st.steps_accepted,
        st.steps_rejected,
        film.calls,
        film.passes as f64 / film.calls as f64
    );
    // The cost of the cycle (Reynolds: 1 454 accepted steps and 1 646 film calls). Before
    // session 6 the flooded cycle took 67 886 calls (the step's load in the content form)
    // and the 20 µm one 17 286 (the integrator's tiny-step trap: every step after a run
    // of cut steps stayed out of the BDF history, at order 1).
    let budget = if supply_m > 1e-3 { 4000 } else { 10_000 };
    assert!(film.calls <= budget, "{} film calls", film.calls);
    assert!(st.steps_accepted <= 4000, "{} steps", st.steps_accepted);
    film
}

#[test]
fn the_mass_conserving_film_balances_mass_on_every_step_and_over_the_cycle() {
    for supply in [0.01, 20e-6] {
        let c = reference_cycle(supply);
        let first = c.first_content_m3.expect("the initial point is committed");
        let cycle = (c.net_inflow_m3 - (c.last_content_m3 - first)).abs() / c.last_content_m3;
        eprintln!(
            "  {} committed steps; worst step balance {:.1e} of the content, hand-over {:.1e}; \
             over the cycle: net inflow {:.4e} m³, content {:.4e} → {:.4e} m³ (min {:.4e}), balance {:.1e}",
            c.steps,
            c.worst_step,
            c.worst_handover,
            c.net_inflow_m3,
            first,
            c.last_content_m3,
            c.min_content_m3,
            cycle
        );
        eprintln!(
            "  step solve (rate form, the integrator's load) against its commit (content form): \
             content {:.1e} of the content; |Δ∫p dA| {:.3e} N, {:.1e} of the cycle's largest \
             ∫p dA {:.3e} N",
            c.worst_split_content,
            c.worst_split_n,
            c.worst_split_n / c.max_pressure_integral_n,
            c.max_pressure_integral_n
        );
        // The committed film (θ, content) differs from the step's through the splitting
        // term θ_c (ḣΔt − Δh) of the storage, the integrator's ė against the gap change
        // over the step: a truncation-size difference (1.1e-4 flooded, 1.5e-3 with a
        // 20 µm supply, whose steps are longer).
        assert!(c.worst_split_content < 5e-3, "{:e}", c.worst_split_content);
        assert!(c.steps > 1000);
        // Each step starts from the content the previous one committed.
        assert!(c.worst_handover <= 1e-12, "{}", c.worst_handover);
        assert!(cycle <= 1e-6, "{cycle:e}");
    }
}

/// cavitationModel = 0 is today's model: two reference cycles (the CLI's `piston
/// simulate --cycles 2`) give, bit for bit, the figures pinned in session 11. Session 9
/// set them when the integrator's Newton test became κ = 0.2 of the tolerance and the
/// outputs' load was carried to the accepted state (`multibody::integrator`'s module
/// docs); session 11 moved them by round-off only (at most 1e-9 relative: the banded
/// LDLᵀ, load sums in lanes, the Newton matrix's Schur complement, the dynamics' reduced
/// system; docs/architecture.md). Those are the figures of the baseline kernels; a CPU
/// with AVX2 and FMA runs the kernels with fused multiply-adds, whose figures (session
/// 13) differ from them by round-off (at most 3e-9 relative, 3e-11 in the first two) and
/// are pinned as well (`piston_lubrication::lubrication::fused_kernels`). Session 17
/// re-set both when held-gap steps became the default (`heldGapReuse`; against main at
/// 0054d65 they moved by at most 2.9e-4, docs/validation.md); session 19 when held-gap
/// loads also took later Newton iterations, cheap Jacobian refreshes and runs of three
/// (against 0054d65 at most 4.1e-4 now, friction loss 4.1e-5, peak sideForce −6.2e-5);
/// session 20 by round-off only (at most 1.9e-10 relative: the film's loads from nodal
/// weights, the Greenwood–Tripp table's shared quadrature, the mechanism's small LU; the
/// two classes agree to 1.2e-11).
/// Against the binary built from main before the
/// mass-conserving film was wired (0054d65) they move by at most issue 12's 0.05 % in
/// friction power loss and peak sideForce, and by less than 0.1 % in the rest: that
/// change is the Newton iteration error, inside the integrator's tolerance (a run at
/// tolerance 1e-7 moves friction loss and peak sideForce by 0.07 %, docs/cavitation.md).
#[test]
fn reynolds_mode_stays_within_0_05_percent_of_main_and_is_pinned_bit_for_bit() {
    use piston_lubrication::simulation::{run_to_periodic, RunOptions};
    let p = Parameters::default();
    assert_eq!(p.cavitation_model, 0.0);
    let options = RunOptions {
        max_cycles: 2,
        ..RunOptions::default()
    };
    let r = run_to_periodic(&p, &GasForce::reference(&p), &options, |_, _, _| {}).unwrap();
    let s = &r.summary;
    let fused = piston_lubrication::lubrication::fused_kernels();
    // (name, value, pin of the baseline kernels, pin with fused multiply-adds (both
    // session 20), main at 0054d65, relative bound against main)
    for (name, got, pin, pin_fused, main, bound) in [
        (
            "frictionPowerLossW",
            s.friction_power_loss_w,
            "170.63105510623387",
            "170.63105510621085",
            "170.62408713090895",
            5e-4,
        ),
        (
            "peakSideForceN",
            s.peak_side_force_n,
            "6903.1075611490105",
            "6903.1075611390015",
            "6903.534719175992",
            5e-4,
        ),
        (
            "minFilmThicknessM",
            s.min_film_thickness_m,
            "2.499210585133571e-05",
            "2.4992105851255313e-05",
            "0.000024997571788982706",
            1e-3,
        ),
        (
            "peakLateralKineticEnergyJ",
            s.peak_lateral_kinetic_energy_j,
            "5.1173894206020935e-05",
            "5.117389420571818e-05",
            "0.00005116873905910472",
            1e-3,
        ),
        (
            "peakFilmPressurePa",
            s.peak_film_pressure_pa,
            "2190680.942993969",
            "2190680.943019916",
            "2190450.503521636",
            1e-3,
        ),
        (
            "lastCycleChangeM",
            s.last_cycle_change_m,
            "2.712366403501295e-05",
            "2.7123664034878846e-05",
            "0.000027112533294552647",
            1e-3,
        ),
    ] {
        let pin: f64 = if fused { pin_fused } else { pin }.parse().unwrap();
        let main: f64 = main.parse().unwrap();
        let rel = (got - main).abs() / main.abs();
        assert!(
            rel <= bound,
            "{name}: {got} vs main {main}: {rel:.2e} > {bound:.0e}"
        );
        assert_eq!(got.to_bits(), pin.to_bits(), "{name}: {got} vs pin {pin}");
    }
    for sample in &r.last_cycle {
        assert_eq!(sample.outputs.oil_filled_fraction, 1.0);
        assert_eq!(sample.outputs.oil_outflow_m3_s, 0.0);
    }
}

/// JFO with a flooded inlet (the default supply) against Reynolds on the reference
/// engine cycle. They are different models: JFO conserves the oil of an opening gap,
/// so a film that ruptured while the gap opened must refill before it carries a
/// squeeze load again, and its cavitated zones shear with θ. The bounds are the
/// measured differences rounded up (a regression guard, not an accuracy claim); the
/// per-arc flooded load on this mesh differs by 2.5 % from discretisation alone
/// (docs/cavitation.md).
#[test]
fn flooded_mass_conserving_film_against_reynolds_on_the_reference_cycle() {
    use piston_lubrication::simulation::{run_to_periodic, RunOptions};
    let options = RunOptions {
        max_cycles: 6,
        ..RunOptions::default()
    };
    let rey = Parameters::default();
    let jfo = Parameters {
        cavitation_model: 1.0,
        ..Parameters::default()
    };
    let gas = GasForce::reference(&rey);
    let t0 = std::time::Instant::now();
    let a = run_to_periodic(&rey, &gas, &options, |_, _, _| {}).unwrap();
    let t_rey = t0.elapsed().as_secs_f64() / a.summary.cycles as f64;
    let t0 = std::time::Instant::now();
    let b = run_to_periodic(&jfo, &gas, &options, |_, _, _| {}).unwrap();
    let t_jfo = t0.elapsed().as_secs_f64() / b.summary.cycles as f64;
    let (sa, sb) = (&a.summary, &b.summary);
    let rel = |x: f64, y: f64| (y - x) / x;
    let d_fric = rel(sa.friction_power_loss_w, sb.friction_power_loss_w);
    let d_side = rel(sa.peak_side_force_n, sb.peak_side_force_n);
    let d_film = rel(sa.min_film_thickness_m, sb.min_film_thickness_m);
    let filled = b
        .last_cycle
        .iter()
        .map(|s| s.outputs.oil_filled_fraction)
        .fold(f64::INFINITY, f64::min);
    eprintln!(
        "Reynolds: {:.2} W, {:.1} N, {:.3} µm, KE {:.3e} J ({} cycles, periodic {}); \
         JFO flooded: {:.2} W ({:+.2} %), {:.1} N ({:+.2} %), {:.3} µm ({:+.2} %), KE {:.3e} J, \
         oil-filled ≥ {filled:.3} ({} cycles, periodic {}); {:.2} s vs {:.2} s per cycle ({:.1}×)",
        sa.friction_power_loss_w,
        sa.peak_side_force_n,
        sa.min_film_thickness_m * 1e6,
        sa.peak_lateral_kinetic_energy_j,
        sa.cycles,
        sa.periodic,
        sb.friction_power_loss_w,
        100.0 * d_fric,
        sb.peak_side_force_n,
        100.0 * d_side,
        sb.min_film_thickness_m * 1e6,
        100.0 * d_film,
        sb.peak_lateral_kinetic_energy_j,
        sb.cycles,
        sb.periodic,
        t_rey,
        t_jfo,
        t_jfo / t_rey
    );
    assert!(sb.periodic);
    // less viscous loss: the cavitated zones shear with θ < 1
    assert!((-0.12..-0.05).contains(&d_fric), "{d_fric}");
    assert!(d_side.abs() < 0.04, "{d_side}");
    assert!(d_film.abs() < 0.05, "{d_film}");
    assert!(filled > 0.8 && filled < 1.0, "{filled}");
}

/// A mass-conserving model restored from a snapshot taken right after initialisation
/// continues bit for bit as the original, with a start mid-stroke and a starved supply
/// (the initial film is partly cavitated); then the same after 200 steps, through
/// serialize/deserialize into a fresh instance.
#[test]
fn a_restored_mass_conserving_model_continues_bit_for_bit_from_its_first_state() {
    use piston_lubrication::model::{Inputs, PistonModel};
    let p = Parameters {
        cavitation_model: 1.0,
        oil_supply_thickness: 20e-6,
        ..Parameters::default()
    };
    let gas = GasForce::reference(&p);
    let w = 1680.0 * PI / 30.0;
    let dt = 4.0 * PI / 1440.0 / w;
    let run = |m: &mut PistonModel, n: usize| -> Vec<u64> {
        let mut out = Vec::new();
        for _ in 0..n {
            m.set_inputs(Inputs {
                crank_speed_rad_s: w,
                gas_force_n: gas.force_n(m.outputs().crank_angle_rad),
            })
            .unwrap();
            m.advance_to(m.time() + dt).unwrap();
            let o = m.outputs();
            out.extend([
                o.side_force_n.to_bits(),
                o.friction_force_n.to_bits(),
                o.oil_filled_fraction.to_bits(),
                o.min_film_thickness_m.to_bits(),
            ]);
        }
        out
    };
    // Start 60° after TDC, where the piston moves fast and the film is starved.
    let start = 60f64.to_radians() / w;
    let mut a = PistonModel::new(p.clone(), start).unwrap();
    assert!(
        a.outputs().oil_filled_fraction < 0.99,
        "{}",
        a.outputs().oil_filled_fraction
    );
    let snap = a.snapshot();
    let mut b = PistonModel::new(p.clone(), start).unwrap();
    b.restore(&snap);
    assert_eq!(run(&mut a, 200), run(&mut b, 200));
    let bytes = PistonModel::serialize(&a.snapshot());
    let mut c = PistonModel::new(p, start).unwrap();
    let s = c.deserialize(&bytes).unwrap();
    c.restore(&s);
    assert_eq!(run(&mut a, 200), run(&mut c, 200));
}

/// Issue 13's cost target, in the deterministic currency of film calls: the periodic
/// (second) flooded cycle of the mass-conserving film takes at most twice the film calls
/// of the Reynolds cycle from the same start, counting for JFO one more solve per
/// Jacobian refresh (its re-solve at the committed state, which `force_evaluations`
/// leaves out). Per call the two cost the same to 1 % in instructions (docs/cavitation.md,
/// "Session 8"), so this is the cost ratio; measured in session 9: 3 017 + 91 against
/// 1 616 (1.92×; 2.16× before the Newton test).
#[test]
fn the_flooded_mass_conserving_cycle_takes_at_most_twice_the_reynolds_film_calls() {
    let second_cycle = |cavitation_model: f64| {
        let p = Parameters {
            cavitation_model,
            ..Parameters::default()
        };
        let gas = GasForce::reference(&p);
        let w = 1680.0 * PI / 30.0;
        let mut cfg = MechanismConfig::from_parameters(&p);
        // Issue 13's target is against a film solve in every step (no held-gap steps,
        // which the mass-conserving film does not take anyway).
        cfg.held_gap_reuse = false;
        let mut mb = Multibody::new(cfg, 0.0, w).unwrap();
        let mut film = FilmSolver::new(&p).unwrap();
        let n = 1440;
        let dt = 4.0 * PI / n as f64 / w;
        let mut before = (0, 0);
        for k in 0..2 * n {
            if k == n {
                before = (mb.state().force_evaluations, mb.state().jacobian_refreshes);
            }
            let g = gas.force_n(mb.state().theta_rad);
            let t = mb.time_s() + dt;
            mb.advance_to(t, StepInputs::held(w, g), &mut film).unwrap();
        }
        (
            mb.state().force_evaluations - before.0,
            mb.state().jacobian_refreshes - before.1,
        )
    };
    let (reynolds, _) = second_cycle(0.0);
    let (jfo, refreshes) = second_cycle(1.0);
    let ratio = (jfo + refreshes) as f64 / reynolds as f64;
    println!(
        "second cycle: Reynolds {reynolds} film calls; JFO {jfo} + {refreshes} re-solves at Jacobian refreshes: {ratio:.3}x"
    );
    assert!(ratio <= 2.0, "{ratio}");
}
