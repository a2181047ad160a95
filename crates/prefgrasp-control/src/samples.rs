//! Recorded grasp samples: the task models of any object from a lab's own
//! grasps, instead of the cup's generators ([`crate::cup::CupTaskData`]).
//!
//! A sample file lists grasps, each a robot grasp that is good for a task
//! (what the robot task model `M_r` of eq. 6-8 is fitted on) or an
//! operator's grasp for a task (the intent model `M` of eq. 5); the mimic
//! weights of eq. 12-13 come from both pools, as for the cup.
//! [`GraspSamples::fit`] gives the same [`CupModels`] the cup's generators
//! give, so every strategy works unchanged on them. The task set is the
//! file's: any names, in the order they first appear (or the order of a
//! task set the caller requires).
//!
//! # The file
//!
//! Attributes are those of [`prefgrasp_kinematics::attributes`] in the
//! object's frame: the unit palm direction, the palm centre (m), and the
//! three closures.
//!
//! **CSV** (comma-separated, one header line, one grasp per line):
//!
//! ```text
//! source,task,palm_direction_x,palm_direction_y,palm_direction_z,palm_centre_x,palm_centre_y,palm_centre_z,closure_thumb,closure_index,closure_middle
//! robot,pour,1,0,0,-0.065,0,0.04,0.75,0.75,0.75
//! operator,pour,0.995,0.0998,0,-0.06,-0.006,0.05,0.7,0.7,0.7
//! ```
//!
//! `source` is `robot` or `operator`; the header must be exactly this one.
//! Fields are read trimmed; task names are written quoted where CSV needs
//! it (a comma, a quote). A task name may be any text without whitespace
//! around it and without control characters.
//!
//! **JSON**:
//!
//! ```json
//! {"version": 1, "samples": [
//!   {"source": "robot", "task": "pour", "attributes": [1, 0, 0, -0.065, 0, 0.04, 0.75, 0.75, 0.75]}
//! ]}
//! ```
//!
//! Every error names where it is (the line of a CSV file, the sample of a
//! JSON file) and the field: an unknown source or task, a wrong number of
//! columns, a value that is not a finite number, a palm direction that is
//! not unit, a task with too few samples of one source to fit its
//! Gaussian.

use std::path::Path;

use prefgrasp_kinematics::attributes::{ATTRIBUTE_COUNT, ATTRIBUTE_NAMES};
use prefgrasp_kinematics::{GraspAttributes, Hand, Vector};
use serde::{Deserialize, Serialize};

use crate::cup::{CupModels, CupTaskData, HumanCommand};
use crate::error::{ControlError, Result};
use crate::gaussian::{GaussianParams, TaskSamples};
use crate::task::TaskSet;

/// The version of the JSON sample file this crate writes and reads.
pub const SAMPLE_FILE_VERSION: u32 = 1;

/// Who made a recorded grasp.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SampleSource {
    /// A robot grasp known to be good for the task (fits `M_r`).
    Robot,
    /// An operator's own grasp for the task (fits the intent model `M`).
    Operator,
}

impl SampleSource {
    /// `"robot"` or `"operator"`, as in the files.
    pub fn name(self) -> &'static str {
        match self {
            SampleSource::Robot => "robot",
            SampleSource::Operator => "operator",
        }
    }

    fn parse(text: &str) -> Option<Self> {
        match text {
            "robot" => Some(SampleSource::Robot),
            "operator" => Some(SampleSource::Operator),
            _ => None,
        }
    }
}

/// The fewest samples per task and source [`GraspSamples::fit`] accepts
/// (a sample covariance needs two; the fit's ridge keeps it positive
/// definite).
pub const MIN_SAMPLES: usize = 2;

/// Recorded robot and operator grasps per task.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspSamples {
    /// Robot grasps per task.
    pub robot: TaskSamples,
    /// Operator grasps per task (the same task set).
    pub operator: TaskSamples,
}

/// One sample of the JSON file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct JsonSample {
    source: SampleSource,
    task: String,
    attributes: Vec<f64>,
}

/// The JSON file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct JsonFile {
    version: u32,
    samples: Vec<JsonSample>,
}

fn error(
    at: impl Into<String>,
    field: impl Into<String>,
    reason: impl Into<String>,
) -> ControlError {
    ControlError::SampleFile {
        at: at.into(),
        field: field.into(),
        reason: reason.into(),
    }
}

/// Rows collected before the task set is known.
struct Rows {
    rows: Vec<(String, SampleSource, String, [f64; ATTRIBUTE_COUNT])>,
}

impl Rows {
    fn into_samples(self, tasks: Option<&TaskSet>) -> Result<GraspSamples> {
        let set = match tasks {
            Some(t) => t.clone(),
            None => {
                let mut names: Vec<&str> = Vec::new();
                for (_, _, task, _) in &self.rows {
                    if !names.contains(&task.as_str()) {
                        names.push(task);
                    }
                }
                if names.is_empty() {
                    return Err(error("file", "samples", "no grasp samples"));
                }
                TaskSet::new(names.iter().copied())?
            }
        };
        let mut robot = TaskSamples::new(set.clone());
        let mut operator = TaskSamples::new(set.clone());
        for (at, source, task, values) in &self.rows {
            let index = set.index(task).map_err(|_| {
                error(
                    at.clone(),
                    "task",
                    format!("`{task}` is not one of the tasks {:?}", set.names()),
                )
            })?;
            match source {
                SampleSource::Robot => robot.push(index, values)?,
                SampleSource::Operator => operator.push(index, values)?,
            }
        }
        if robot.is_empty() && operator.is_empty() {
            return Err(error("file", "samples", "no grasp samples"));
        }
        Ok(GraspSamples { robot, operator })
    }
}

/// Checks a task name: not empty, no whitespace around it (CSV fields are
/// read trimmed), no control characters.
fn check_task(at: &str, name: &str) -> Result<()> {
    if name.is_empty() {
        return Err(error(at, "task", "empty task name"));
    }
    if name.trim() != name {
        return Err(error(
            at,
            "task",
            format!("`{name}` has whitespace around it"),
        ));
    }
    if name.chars().any(char::is_control) {
        return Err(error(
            at,
            "task",
            format!("{name:?} has a control character"),
        ));
    }
    Ok(())
}

/// Checks one grasp's values: finite, a unit palm direction.
fn grasp(at: &str, values: [f64; ATTRIBUTE_COUNT]) -> Result<[f64; ATTRIBUTE_COUNT]> {
    GraspAttributes::from_array(values)
        .map(|g| *g.as_array())
        .map_err(|e| match e {
            prefgrasp_kinematics::Error::InvalidAttribute { attribute, reason } => {
                error(at, attribute, reason)
            }
            other => error(at, "attributes", other.to_string()),
        })
}

impl GraspSamples {
    /// The header line of the CSV file.
    pub fn csv_header() -> String {
        let mut h = String::from("source,task");
        for n in ATTRIBUTE_NAMES {
            h.push(',');
            h.push_str(n);
        }
        h
    }

    /// Reads the CSV form (see the module docs). With `tasks`, every task
    /// named must be one of them and the samples take their order; without,
    /// the tasks are the file's, in the order they first appear.
    ///
    /// # Errors
    /// [`ControlError::SampleFile`] naming the line and the field.
    pub fn from_csv(text: &str, tasks: Option<&TaskSet>) -> Result<Self> {
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let mut rows = Rows { rows: Vec::new() };
        let mut header_seen = false;
        for record in reader.records() {
            let record = record.map_err(|e| {
                let line = e.position().map_or(0, |p| p.line());
                error(format!("line {line}"), "record", e.to_string())
            })?;
            let line = record.position().map_or(0, |p| p.line());
            let at = format!("line {line}");
            if record.iter().all(str::is_empty) {
                continue;
            }
            if !header_seen {
                let got: Vec<&str> = record.iter().collect();
                let want = Self::csv_header();
                if got.join(",") != want {
                    return Err(error(
                        at,
                        "header",
                        format!("expected `{want}`, got `{}`", got.join(",")),
                    ));
                }
                header_seen = true;
                continue;
            }
            if record.len() != 2 + ATTRIBUTE_COUNT {
                return Err(error(
                    at,
                    "columns",
                    format!("{} columns, expected {}", record.len(), 2 + ATTRIBUTE_COUNT),
                ));
            }
            let source = SampleSource::parse(&record[0]).ok_or_else(|| {
                error(
                    at.clone(),
                    "source",
                    format!("`{}` is not `robot` or `operator`", &record[0]),
                )
            })?;
            let task = record[1].to_owned();
            check_task(&at, &task)?;
            let mut values = [0.0; ATTRIBUTE_COUNT];
            for (k, v) in values.iter_mut().enumerate() {
                let text = &record[2 + k];
                *v = text.parse::<f64>().map_err(|_| {
                    error(
                        at.clone(),
                        ATTRIBUTE_NAMES[k],
                        format!("`{text}` is not a number"),
                    )
                })?;
            }
            let values = grasp(&at, values)?;
            rows.rows.push((at, source, task, values));
        }
        if !header_seen {
            return Err(error("file", "header", "empty file"));
        }
        rows.into_samples(tasks)
    }

    /// Reads the JSON form (see the module docs); `tasks` as in
    /// [`GraspSamples::from_csv`].
    ///
    /// # Errors
    /// [`ControlError::SampleFile`] naming the sample (`samples[k]`) and the
    /// field, or the line and column of a malformed file.
    pub fn from_json(text: &str, tasks: Option<&TaskSet>) -> Result<Self> {
        let file: JsonFile = serde_json::from_str(text).map_err(|e| {
            error(
                format!("line {} column {}", e.line(), e.column()),
                "json",
                e.to_string(),
            )
        })?;
        if file.version != SAMPLE_FILE_VERSION {
            return Err(error(
                "file",
                "version",
                format!(
                    "version {} (this build reads {SAMPLE_FILE_VERSION})",
                    file.version
                ),
            ));
        }
        let mut rows = Rows { rows: Vec::new() };
        for (k, s) in file.samples.into_iter().enumerate() {
            let at = format!("samples[{k}]");
            check_task(&at, &s.task)?;
            let values: [f64; ATTRIBUTE_COUNT] =
                s.attributes.as_slice().try_into().map_err(|_| {
                    error(
                        at.clone(),
                        "attributes",
                        format!("{} values, expected {ATTRIBUTE_COUNT}", s.attributes.len()),
                    )
                })?;
            let values = grasp(&at, values)?;
            rows.rows.push((at, s.source, s.task, values));
        }
        rows.into_samples(tasks)
    }

    /// Reads a sample file by its extension (`.csv` or `.json`, any case).
    ///
    /// # Errors
    /// [`ControlError::SampleFile`] for an unreadable file or another
    /// extension; the errors of [`GraspSamples::from_csv`] and
    /// [`GraspSamples::from_json`].
    pub fn load(path: &Path, tasks: Option<&TaskSet>) -> Result<Self> {
        let at = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| error(&at, "file", e.to_string()))?;
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("csv") => Self::from_csv(&text, tasks),
            Some("json") => Self::from_json(&text, tasks),
            _ => Err(error(at, "extension", "expected `.csv` or `.json`")),
        }
    }

    /// The samples the cup's generators draw ([`CupTaskData::robot_samples`]
    /// from `seed`, [`CupTaskData::human_samples`] from `seed + 1`, as
    /// [`CupModels::fit`] draws them): the built-in cup as a sample file.
    ///
    /// # Errors
    /// The generators' errors.
    pub fn from_cup(data: &CupTaskData, per_task: usize, seed: u64) -> Result<Self> {
        Ok(Self {
            robot: data.robot_samples(per_task, seed)?,
            operator: data.human_samples(per_task, seed.wrapping_add(1))?,
        })
    }

    /// The tasks.
    pub fn tasks(&self) -> &TaskSet {
        self.robot.tasks()
    }

    /// Every sample with its source and task index, task by task (the
    /// robot's grasps of a task, then the operator's): the tasks first
    /// appear in their order, so a file written from these samples reads
    /// back with the same task order.
    fn rows(&self) -> impl Iterator<Item = (SampleSource, usize, &[f64; ATTRIBUTE_COUNT])> {
        (0..self.tasks().len()).flat_map(move |t| {
            self.robot
                .samples(t)
                .iter()
                .map(move |a| (SampleSource::Robot, t, a))
                .chain(
                    self.operator
                        .samples(t)
                        .iter()
                        .map(move |a| (SampleSource::Operator, t, a)),
                )
        })
    }

    /// The CSV form; reading it back gives these samples exactly (values
    /// are written in their shortest round-trip form, task names quoted
    /// where CSV needs it).
    ///
    /// # Errors
    /// [`ControlError::SampleFile`] if writing fails (not expected).
    pub fn to_csv(&self) -> Result<String> {
        let names = self.tasks().names();
        let mut w = csv::WriterBuilder::new().from_writer(Vec::new());
        let fail = |e: csv::Error| error("file", "csv", e.to_string());
        let mut header = vec!["source", "task"];
        header.extend(ATTRIBUTE_NAMES);
        w.write_record(&header).map_err(fail)?;
        for (source, task, a) in self.rows() {
            let mut row = vec![source.name().to_owned(), names[task].clone()];
            row.extend(a.iter().map(f64::to_string));
            w.write_record(&row).map_err(fail)?;
        }
        let bytes = w
            .into_inner()
            .map_err(|e| error("file", "csv", e.to_string()))?;
        String::from_utf8(bytes).map_err(|e| error("file", "csv", e.to_string()))
    }

    /// The JSON form; reading it back gives these samples exactly.
    ///
    /// # Errors
    /// [`ControlError::SampleFile`] if serialisation fails (not expected).
    pub fn to_json(&self) -> Result<String> {
        let names = self.tasks().names();
        let file = JsonFile {
            version: SAMPLE_FILE_VERSION,
            samples: self
                .rows()
                .map(|(source, task, a)| JsonSample {
                    source,
                    task: names[task].clone(),
                    attributes: a.to_vec(),
                })
                .collect(),
        };
        serde_json::to_string_pretty(&file).map_err(|e| error("file", "json", e.to_string()))
    }

    /// Every operator grasp as a command of the human hand `hand`, task by
    /// task in file order, habit `recorded` ([`HumanCommand::realise`]):
    /// the palm's forward axis is horizontal, across the palm direction
    /// (`palm_direction x z`, as the cup's side grasps hold it), or `+x`
    /// for a palm facing up or down (within 6 degrees). For a simulated
    /// study of a lab's object (`examples/custom_object.rs`).
    ///
    /// # Errors
    /// Kinematics errors realising a grasp on `hand`.
    pub fn operator_commands(&self, hand: &Hand) -> Result<Vec<HumanCommand>> {
        let mut out = Vec::with_capacity(self.operator.len());
        for (task, a) in self.operator.iter() {
            let a = GraspAttributes::from_slice(a)?;
            let across = a.palm_direction().cross(Vector::Z);
            let forward = if across.length() > 0.1 {
                across.normalize()
            } else {
                Vector::X
            };
            out.push(HumanCommand::realise(hand, task, "recorded", &a, forward)?);
        }
        Ok(out)
    }

    /// The robot task model `M_r`, the intent model `M` (both with
    /// `params`) and the mimic weights (default [`crate::kl::MimicWeightParams`]), as
    /// [`CupModels::fit`] fits the cup's.
    ///
    /// # Errors
    /// [`ControlError::SampleFile`] naming the task and source with fewer
    /// than [`MIN_SAMPLES`] samples; the fitting errors (e.g.
    /// [`ControlError::SingularCovariance`] for degenerate samples with
    /// ridge 0).
    pub fn fit(&self, params: &GaussianParams) -> Result<CupModels> {
        for (source, samples) in [
            (SampleSource::Robot, &self.robot),
            (SampleSource::Operator, &self.operator),
        ] {
            for (t, name) in samples.tasks().names().iter().enumerate() {
                let n = samples.samples(t).len();
                if n < MIN_SAMPLES {
                    return Err(error(
                        "file",
                        format!("task `{name}` ({})", source.name()),
                        format!("{n} samples; fitting its Gaussian needs at least {MIN_SAMPLES}"),
                    ));
                }
            }
        }
        CupModels::from_samples(&self.robot, &self.operator, params)
    }
}
