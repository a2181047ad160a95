//! A simulated teleoperation stream: an operator's commands at a control
//! loop's rate while they make grasps of the cup, for measuring an assistant
//! cycle by cycle (the `teleop_stream` example, the `assist` bench).
//!
//! Simulated, not recorded: a lab measures its own loop on its operators'
//! recorded commands instead (any sequence of [`HandConfiguration`]s of the
//! human hand).
//!
//! Each grasp is a smooth trajectory in three phases of minimum-jerk motion:
//! approach (the open hand comes in from 12 cm back along the palm
//! direction, turned by up to 0.3 rad), pre-shape (the fingers close to 60 %
//! of the grasp while the palm reaches it), grasp (the fingers close), with
//! a seeded tremor of about 1 mm and 0.01 rad on top. Between grasps the
//! operator lets go (an assistant is reset there).

use prefgrasp_control::cup::{CupTaskData, HAND_OVER_TASK, HumanCommand, MOVE_TASK, USE_TASK};
use prefgrasp_control::rand::rngs::StdRng;
use prefgrasp_control::rand::{RngExt, SeedableRng};
use prefgrasp_kinematics::{Hand, HandConfiguration, Pose, Rotation, Vector};

use crate::error::{Result, StudyError};

/// Minimum-jerk time scaling of `t` in [0, 1]: `10 t³ - 15 t⁴ + 6 t⁵`
/// (`t` clamped to [0, 1]).
pub fn min_jerk(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * t * (10.0 - 15.0 * t + 6.0 * t * t)
}

/// A sampled command of `task` with the given habit (e.g. `"handle"`,
/// `"top"`), by rejection: up to 200 draws of
/// [`CupTaskData::sample_command`].
///
/// # Errors
/// [`StudyError::Unusable`] when no draw has the habit; the sampler's errors.
pub fn command_with_habit(
    human: &Hand,
    data: &CupTaskData,
    task: usize,
    habit: &str,
    rng: &mut StdRng,
) -> Result<HumanCommand> {
    for _ in 0..200 {
        let c = data.sample_command(human, task, rng)?;
        if c.habit == habit {
            return Ok(c);
        }
    }
    Err(StudyError::Unusable {
        reason: format!("no `{habit}` command of task {task} in 200 draws"),
    })
}

/// One grasp of the stream: where the operator's hand starts, where it
/// pre-shapes, where it ends, and its open and closed joints.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamGrasp {
    /// The task index of the command the grasp ends in.
    pub task: usize,
    /// Its habit.
    pub habit: &'static str,
    /// The pose the approach starts from.
    pub start: Pose,
    /// The pose the pre-shape starts from (3 cm back along the palm
    /// direction).
    pub pre: Pose,
    /// The command's pose.
    pub end: Pose,
    /// The open hand's joints.
    pub open: Vec<f64>,
    /// The command's joints.
    pub closed: Vec<f64>,
}

impl StreamGrasp {
    /// The grasp that ends in `command`: it starts 12 cm back along the palm
    /// direction, the palm turned by up to 0.3 rad about a random axis.
    pub fn ending_in(human: &Hand, command: &HumanCommand, rng: &mut StdRng) -> Self {
        let end = command.configuration.base;
        let dir = command.attributes.palm_direction();
        let axis = Vector::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        )
        .normalize_or(Vector::Z);
        let turn = Rotation::from_axis_angle(axis, rng.random_range(-0.3..0.3));
        Self {
            task: command.task,
            habit: command.habit,
            start: Pose::from_parts(end.translation - 0.12 * dir, turn * end.rotation),
            pre: Pose::from_parts(end.translation - 0.03 * dir, end.rotation),
            end,
            open: human.joints_from_closures([0.0; 3]),
            closed: command.configuration.joints.clone(),
        }
    }

    /// The operator's hand at phase `s` in [0, 1] of the grasp (approach to
    /// 0.5, pre-shape to 0.75, then the grasp), with the tremor at time `t`
    /// seconds.
    pub fn at(&self, s: f64, tremor: &Tremor, t: f64) -> HandConfiguration {
        let (pose, closure) = if s < 0.5 {
            let u = min_jerk(s / 0.5);
            (self.start.lerp(&self.pre, u), 0.3 * u)
        } else if s < 0.75 {
            let u = min_jerk((s - 0.5) / 0.25);
            (self.pre.lerp(&self.end, u), 0.3 + 0.3 * u)
        } else {
            let u = min_jerk((s - 0.75) / 0.25);
            (self.end, 0.6 + 0.4 * u)
        };
        let joints = self
            .open
            .iter()
            .zip(&self.closed)
            .map(|(a, b)| a + closure * (b - a))
            .collect();
        let (dp, dr) = tremor.at(t);
        HandConfiguration {
            base: Pose::from_parts(pose.translation + dp, dr * pose.rotation),
            joints,
        }
    }
}

/// A smooth seeded tremor: three sinusoids per axis (4-11 Hz), about 1 mm in
/// translation and 0.01 rad in rotation.
#[derive(Debug, Clone, PartialEq)]
pub struct Tremor {
    waves: Vec<(f64, f64, f64)>,
}

impl Tremor {
    /// A tremor drawn from `rng`.
    pub fn new(rng: &mut StdRng) -> Self {
        let waves = (0..18)
            .map(|_| {
                (
                    rng.random_range(4.0..11.0),
                    rng.random_range(0.0..std::f64::consts::TAU),
                    rng.random_range(0.5..1.0),
                )
            })
            .collect();
        Self { waves }
    }

    /// The tremor's translation and rotation at time `t` seconds.
    pub fn at(&self, t: f64) -> (Vector, Rotation) {
        let v = |i: usize| {
            self.waves[3 * i..3 * i + 3]
                .iter()
                .map(|(f, p, a)| a * (std::f64::consts::TAU * f * t + p).sin())
                .sum::<f64>()
                / 2.0
        };
        let dp = Vector::new(v(0), v(1), v(2)) * 1e-3;
        let w = Vector::new(v(3), v(4), v(5)) * 0.01;
        (dp, Rotation::from_scaled_axis(w))
    }
}

/// One cycle of a stream.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamCycle {
    /// The grasp it belongs to.
    pub grasp: usize,
    /// Its phase in the grasp, in [0, 1].
    pub phase: f64,
    /// Whether it is the grasp's first cycle (the operator let go before
    /// it: reset the assistant).
    pub first: bool,
    /// The operator's hand.
    pub configuration: HandConfiguration,
}

/// A stream's length and rate, each positive and finite.
fn check_timing(seconds: f64, hz: f64) -> Result<()> {
    for (field, v) in [("seconds", seconds), ("hz", hz)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(crate::error::invalid(field, format!("{v} is not positive")));
        }
    }
    Ok(())
}

/// An operator's stream: four grasps of the cup (Use by the handle, Move
/// from the top or side, Hand Over by the rim, Use by the body) made in
/// `seconds` at `hz` cycles a second, with one tremor throughout.
#[derive(Debug, Clone, PartialEq)]
pub struct TeleopStream {
    /// The grasps, in order.
    pub grasps: Vec<StreamGrasp>,
    /// The tremor.
    pub tremor: Tremor,
    /// Cycles a second.
    pub hz: f64,
    /// The stream's length in seconds.
    pub seconds: f64,
}

impl TeleopStream {
    /// The stream of seed `seed`: the Move habit (top or side), the four
    /// commands, their approaches and the tremor are drawn in that order.
    ///
    /// # Errors
    /// [`StudyError::InvalidConfig`] for a rate or length that is not
    /// positive and finite; as [`command_with_habit`].
    pub fn simulated(
        human: &Hand,
        data: &CupTaskData,
        seed: u64,
        seconds: f64,
        hz: f64,
    ) -> Result<Self> {
        check_timing(seconds, hz)?;
        let mut rng = StdRng::seed_from_u64(seed);
        let move_habit = if rng.random::<bool>() { "top" } else { "side" };
        let plan = [
            (USE_TASK, "handle"),
            (MOVE_TASK, move_habit),
            (HAND_OVER_TASK, "rim"),
            (USE_TASK, "body"),
        ];
        let mut grasps = Vec::with_capacity(plan.len());
        for (task, habit) in plan {
            let c = command_with_habit(human, data, task, habit, &mut rng)?;
            grasps.push(StreamGrasp::ending_in(human, &c, &mut rng));
        }
        let tremor = Tremor::new(&mut rng);
        Ok(Self {
            grasps,
            tremor,
            hz,
            seconds,
        })
    }

    /// A stream of grasps ending in `commands` in turn (any object's: a
    /// lab's recorded operator grasps, say), each approached as in
    /// [`TeleopStream::simulated`]; the approaches and then the tremor are
    /// drawn from `seed`.
    ///
    /// # Errors
    /// [`StudyError::InvalidConfig`] for no commands, or a rate or length
    /// that is not positive and finite.
    pub fn through(
        human: &Hand,
        commands: &[HumanCommand],
        seed: u64,
        seconds: f64,
        hz: f64,
    ) -> Result<Self> {
        check_timing(seconds, hz)?;
        if commands.is_empty() {
            return Err(crate::error::invalid(
                "commands",
                "no command to end a grasp in",
            ));
        }
        let mut rng = StdRng::seed_from_u64(seed);
        let grasps = commands
            .iter()
            .map(|c| StreamGrasp::ending_in(human, c, &mut rng))
            .collect();
        let tremor = Tremor::new(&mut rng);
        Ok(Self {
            grasps,
            tremor,
            hz,
            seconds,
        })
    }

    /// The number of cycles, `round(seconds * hz)`.
    pub fn len(&self) -> usize {
        (self.seconds * self.hz).round() as usize
    }

    /// Whether the stream has no cycle.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Cycles per grasp (the last grasp may have fewer).
    pub fn cycles_per_grasp(&self) -> usize {
        self.len().div_ceil(self.grasps.len().max(1)).max(1)
    }

    /// Cycle `i` (`i < len()`; the grasps share the cycles equally).
    pub fn cycle(&self, i: usize) -> StreamCycle {
        let per_grasp = self.cycles_per_grasp();
        let grasp = (i / per_grasp).min(self.grasps.len().saturating_sub(1));
        let phase = (i % per_grasp) as f64 / (per_grasp - 1).max(1) as f64;
        let t = i as f64 / self.hz;
        StreamCycle {
            grasp,
            phase,
            first: i.is_multiple_of(per_grasp),
            configuration: self.grasps[grasp].at(phase, &self.tremor, t),
        }
    }

    /// Every cycle in order.
    pub fn cycles(&self) -> impl Iterator<Item = StreamCycle> + '_ {
        (0..self.len()).map(|i| self.cycle(i))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_jerk_starts_and_ends_at_rest() {
        assert_eq!(min_jerk(0.0), 0.0);
        assert_eq!(min_jerk(1.0), 1.0);
        assert_eq!(min_jerk(-1.0), 0.0);
        assert!((min_jerk(0.5) - 0.5).abs() < 1e-15);
        // zero velocity at both ends: a central difference is O(h²)
        let h = 1e-4;
        assert!(min_jerk(h) < 1e-10 && 1.0 - min_jerk(1.0 - h) < 1e-10);
    }

    #[test]
    fn a_stream_is_smooth_and_ends_each_grasp_in_its_command() {
        let human = prefgrasp_kinematics::builtin::human().expect("human");
        let data = CupTaskData::default();
        let s = TeleopStream::simulated(&human, &data, 1, 2.0, 200.0).expect("stream");
        assert_eq!(s.len(), 400);
        assert_eq!(s.cycles_per_grasp(), 100);
        let cycles: Vec<_> = s.cycles().collect();
        assert_eq!(cycles.iter().filter(|c| c.first).count(), 4);
        let habits: Vec<_> = s.grasps.iter().map(|g| g.habit).collect();
        assert_eq!(habits[0], "handle");
        assert!(habits[1] == "top" || habits[1] == "side");
        assert_eq!(&habits[2..], ["rim", "body"]);
        for (gi, g) in s.grasps.iter().enumerate() {
            let last = &cycles[gi * 100 + 99];
            assert_eq!(last.phase, 1.0);
            // the command's joints, and its pose up to the tremor
            assert_eq!(last.configuration.joints, g.closed);
            let d = (last.configuration.base.translation - g.end.translation).length();
            assert!(d < 3e-3, "{d}");
            let first = &cycles[gi * 100];
            assert_eq!(first.configuration.joints, g.open);
            let d0 = (first.configuration.base.translation - g.start.translation).length();
            assert!(d0 < 3e-3, "{d0}");
        }
        // within a grasp, no jump between cycles above 1 cm
        for w in cycles.windows(2).filter(|w| !w[1].first) {
            let d = (w[1].configuration.base.translation - w[0].configuration.base.translation)
                .length();
            assert!(d < 1e-2, "{d}");
        }
        // the same stream through the same commands' grasps: each ends in
        // its command
        let commands: Vec<HumanCommand> = (0..3)
            .map(|i| {
                data.sample_command(&human, i % 3, &mut StdRng::seed_from_u64(i as u64))
                    .expect("command")
            })
            .collect();
        let through = TeleopStream::through(&human, &commands, 2, 1.5, 200.0).expect("stream");
        assert_eq!(through.grasps.len(), 3);
        assert_eq!(through.len(), 300);
        for (g, c) in through.grasps.iter().zip(&commands) {
            assert_eq!(g.end, c.configuration.base);
            assert_eq!(g.closed, c.configuration.joints);
            assert_eq!(g.task, c.task);
        }
        assert!(TeleopStream::through(&human, &[], 2, 1.0, 200.0).is_err());
        assert!(TeleopStream::through(&human, &commands, 2, -1.0, 200.0).is_err());
        assert!(TeleopStream::simulated(&human, &data, 1, 0.0, 200.0).is_err());
        assert!(TeleopStream::simulated(&human, &data, 1, 1.0, f64::NAN).is_err());
    }
}
