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
        assert!(c.steps > 1000);
        // Each step starts from the content the previous one committed.
        assert!(c.worst_handover <= 1e-12, "{}", c.worst_handover);
        assert!(cycle <= 1e-6, "{cycle:e}");
    }
}
