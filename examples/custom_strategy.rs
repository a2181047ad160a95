//! A fourth assistance strategy (fingertip-wise optimisation, Table I) implemented as a `Strategy`, then retraining with four strategies on simulated trials.
//!
//! `cargo run --release --example custom_strategy`. The trials come from the
//! SIMULATED evaluators of `prefgrasp-study`; they judge the new strategy by
//! its features like the others, with no attitude toward it.

use std::error::Error;
use std::time::Instant;

use prefgrasp::AssistantModel;
use prefgrasp::assistant::TrainSettings;
use prefgrasp::control::feasible::project;
use prefgrasp::control::prelude::{
    CupModels, CupTaskData, MOVE_TASK, Proposal, SeedableRng, SolveReport, SolveStatus, Strategy,
    StrategyInput,
};
use prefgrasp::control::rand::rngs::StdRng;
use prefgrasp::kinematics::attributes::CLOSURES;
use prefgrasp::kinematics::{GraspAttributes, Hand, LimitMode, Vector, builtin};
use prefgrasp::study::scenario::{Scenario, builtin_robot_hands};
use prefgrasp::study::simulate::SimulationConfig;
use prefgrasp::{Assistant, Command};

/// Fingertip-wise optimisation: keep the operator's palm pose (projected into
/// the robot's bounds, as the mimic strategy does) and choose the closures
/// whose fingertips come closest to the operator's, role by role (thumb,
/// index, middle), by coordinate descent over a grid of closures.
#[derive(Debug)]
struct FingertipStrategy {
    /// The human hand, to place the operator's fingertips from `H`.
    human: Hand,
    /// Grid points per closure.
    grid: usize,
    /// Coordinate-descent sweeps.
    sweeps: usize,
}

impl FingertipStrategy {
    fn cost(
        &self,
        hand: &Hand,
        x: &[f64; 9],
        hint: Vector,
        target: &[Vector; 3],
    ) -> prefgrasp::control::Result<f64> {
        let a = GraspAttributes::from_array_normalised(*x)?;
        let cfg = hand.configuration_from_attributes(&a, hint, LimitMode::Clamp)?;
        let tips = hand.role_fingertips(&cfg)?;
        Ok(tips
            .iter()
            .zip(target)
            .map(|(r, h)| (*r - *h).length_squared())
            .sum())
    }
}

impl Strategy for FingertipStrategy {
    fn name(&self) -> &str {
        "fingertip"
    }

    fn propose(&self, input: &StrategyInput<'_>) -> prefgrasp::control::Result<Proposal> {
        let start = Instant::now();
        let hint = input.forward_hint.unwrap_or(Vector::Z);
        // Where the operator's fingertips are (the human hand realising H).
        let human =
            self.human
                .configuration_from_attributes(input.human, hint, LimitMode::Clamp)?;
        let target = self.human.role_fingertips(&human)?;
        // The palm as close to the operator's as the bounds allow.
        let mut x = project(input.human.as_array(), input.bounds);
        let mut best = self.cost(input.hand, &x, hint, &target)?;
        let mut evaluations = 1;
        for _ in 0..self.sweeps {
            for i in CLOSURES {
                let (lo, hi) = (input.bounds.lower[i], input.bounds.upper[i]);
                for g in 0..self.grid {
                    let mut y = x;
                    y[i] = lo + (hi - lo) * g as f64 / (self.grid - 1) as f64;
                    let c = self.cost(input.hand, &y, hint, &target)?;
                    evaluations += 1;
                    if c < best {
                        best = c;
                        x = y;
                    }
                }
            }
        }
        let attributes = GraspAttributes::from_array_normalised(x)?;
        let configuration =
            input
                .hand
                .configuration_from_attributes(&attributes, hint, LimitMode::Clamp)?;
        Ok(Proposal {
            strategy: self.name().to_owned(),
            attributes,
            configuration,
            report: SolveReport {
                status: SolveStatus::Converged,
                iterations: evaluations,
                qp_solves: 0,
                starts: 1,
                starts_optimised: 1,
                objective: best,
                kkt_residual: 0.0,
                max_violation: input.bounds.violation(attributes.as_slice()),
                regions: 0,
                flat_runs: 0,
                support_task: None,
                curve_runs: 0,
                elapsed: start.elapsed(),
            },
        })
    }
}

fn fingertip() -> Result<Box<dyn Strategy + Send + Sync>, Box<dyn Error>> {
    Ok(Box::new(FingertipStrategy {
        human: builtin::human()?,
        grid: 11,
        sweeps: 2,
    }))
}

fn main() -> Result<(), Box<dyn Error>> {
    // The built-in three strategies and the new one after them.
    let mut strategies = CupModels::builtin()?.strategies();
    strategies.push(fingertip()?);

    // The simulated study with four strategies.
    let config = SimulationConfig::default();
    let scenario = Scenario::generate_with(
        &strategies,
        config.commands_per_task,
        config.command_seed,
        config.image_side,
        builtin_robot_hands()?,
        |_, _| {},
    )?;
    let trials = config.rank(scenario)?.trials;
    println!(
        "{} SIMULATED trials ranking {:?}",
        trials.trials.len(),
        trials.strategies
    );
    for hand in ["three_finger", "two_finger"] {
        let mut firsts = vec![0usize; trials.strategies.len()];
        for t in trials.trials.iter().filter(|t| t.hand == hand) {
            if let Some(k) = t.rank.iter().position(|&r| r == 1) {
                firsts[k] += 1;
            }
        }
        let shares: Vec<String> = trials
            .strategies
            .iter()
            .zip(&firsts)
            .map(|(s, n)| format!("{s} {n}"))
            .collect();
        println!("  {hand}: first choices {}", shares.join(", "));
    }

    // Retrain the 3-finger model with four strategies.
    let hand = builtin::three_finger()?;
    let (model, test) = AssistantModel::train(
        &trials,
        hand.name(),
        |t| t.hand == "three_finger",
        &TrainSettings::default(),
        "custom_strategy example: four strategies, SIMULATED trials",
    )?;
    println!(
        "retrained with four strategies: held-out exact-order accuracy {:.3}, least-preferred accuracy {:.3}, top-1 {:.3}",
        test.accuracy, test.least_preferred_accuracy, test.top1_accuracy
    );

    // An assistant that ranks all four.
    let mut assistant = Assistant::builder(hand)
        .add_strategy(fingertip()?)
        .model(model)
        .build()?;
    let human = builtin::human()?;
    let command =
        CupTaskData::default().sample_command(&human, MOVE_TASK, &mut StdRng::seed_from_u64(4))?;
    let out = assistant.assist(&Command::new(command.configuration))?;
    println!("\na Move command:");
    for (r, p) in out.ranking.iter().zip(&out.proposals) {
        println!(
            "  {:<10} rank {}  score {:6.3}  solve {:?} in {:?}",
            r.strategy, r.rank, r.score, p.report.status, p.report.elapsed
        );
    }
    println!(
        "chosen: {} (confidence {:.2})",
        out.grasp().strategy,
        out.confidence
    );
    Ok(())
}
