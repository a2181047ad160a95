//! Trained models with what they need to be used: [`AssistantModel`], its
//! file format, its training and the shipped models.

use serde::{Deserialize, Serialize};

use super::{AssistError, Calibration, Result};
use crate::features::FeatureGrasp;
use crate::kinematics::builtin;
use crate::model::PreferenceModel;

/// A trained preference model with what it needs to be used: the feature
/// names it was trained on, its confidence calibration and provenance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AssistantModel {
    /// Format version (1).
    pub format_version: u32,
    /// The robot hand it was trained for.
    pub hand: String,
    /// The strategy names, in output order.
    pub strategies: Vec<String>,
    /// The feature names, in input order.
    pub features: Vec<String>,
    /// The grasp the features were computed on (issue 13): the executed
    /// grasp (each proposal settled on the object) or the paper's planned
    /// grasp. An assistant computes its features the same way. Files
    /// without it were written before the execution stage, on planned
    /// grasps, and load as [`FeatureGrasp::Planned`].
    #[serde(default = "planned")]
    pub features_on: FeatureGrasp,
    /// The network (with its normaliser), in the model crate's own file
    /// format (validated on load).
    #[serde(with = "model_as_json")]
    pub model: PreferenceModel,
    /// The confidence calibration.
    pub calibration: Calibration,
    /// How it was made (e.g. "simulated study, seed 1, SMUWT").
    pub provenance: String,
}

fn planned() -> FeatureGrasp {
    FeatureGrasp::Planned
}

/// (De)serialises a [`PreferenceModel`] through its own validated JSON format.
mod model_as_json {
    use serde::de::Error as _;
    use serde::ser::Error as _;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    use crate::model::PreferenceModel;

    pub fn serialize<S: Serializer>(
        m: &PreferenceModel,
        s: S,
    ) -> std::result::Result<S::Ok, S::Error> {
        let text = m.to_json().map_err(S::Error::custom)?;
        let value: serde_json::Value = serde_json::from_str(&text).map_err(S::Error::custom)?;
        value.serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(
        d: D,
    ) -> std::result::Result<PreferenceModel, D::Error> {
        let value = serde_json::Value::deserialize(d)?;
        PreferenceModel::from_json(&value.to_string()).map_err(D::Error::custom)
    }
}

/// The format version of [`AssistantModel`] files.
pub const ASSISTANT_MODEL_VERSION: u32 = 1;

impl AssistantModel {
    /// Parses a model file (JSON).
    ///
    /// # Errors
    /// [`AssistError::ModelFile`] for malformed JSON, another version, or
    /// names that do not fit the network.
    pub fn from_json(text: &str) -> Result<Self> {
        let m: Self = serde_json::from_str(text).map_err(|e| AssistError::ModelFile {
            reason: e.to_string(),
        })?;
        if m.format_version != ASSISTANT_MODEL_VERSION {
            return Err(AssistError::ModelFile {
                reason: format!(
                    "version {} is not the supported {ASSISTANT_MODEL_VERSION}",
                    m.format_version
                ),
            });
        }
        if m.strategies.len() != m.model.strategies() || m.features.len() != m.model.features() {
            return Err(AssistError::ModelFile {
                reason: format!(
                    "{} strategies x {} features named, the network takes {} x {}",
                    m.strategies.len(),
                    m.features.len(),
                    m.model.strategies(),
                    m.model.features()
                ),
            });
        }
        Ok(m)
    }

    /// The model as JSON.
    ///
    /// # Errors
    /// [`AssistError::ModelFile`] if serialisation fails.
    pub fn to_json(&self) -> Result<String> {
        serde_json::to_string_pretty(self).map_err(|e| AssistError::ModelFile {
            reason: e.to_string(),
        })
    }
}

/// How [`AssistantModel::train`] trains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainSettings {
    /// Hidden layer widths (default one layer of 10).
    pub hidden: &'static [usize],
    /// The trainer (default SMUWT, the paper's 20 stages x 200 iterations).
    pub smu: crate::model::SmuConfig,
    /// Train / validation / test fractions (default 70 / 15 / 15).
    pub fractions: crate::model::SplitFractions,
    /// Seed of the split and of the initial weights.
    pub seed: u64,
    /// The grasp the trials' features were computed on (recorded in the
    /// model; default: executed, as the simulated study computes them).
    pub features_on: FeatureGrasp,
    /// Whether to choose the model family and its regularisation by
    /// validation over whole commands ([`crate::model::select()`] with
    /// [`crate::model::SelectConfig::default`], seeded with `seed`)
    /// instead of the paper's protocol (`hidden` and `smu`). Default false:
    /// the paper's. With it the split is by whole commands (the test
    /// metrics are on commands the model never saw), the selection and the
    /// fit see the training commands only and the calibration the
    /// validation commands; [`AssistantModel::train_selected`] takes the
    /// selection's settings.
    pub select: bool,
}

impl Default for TrainSettings {
    fn default() -> Self {
        Self {
            hidden: crate::model::DEFAULT_HIDDEN,
            smu: crate::model::SmuConfig::default().metric(crate::model::SmuMetric::WeightTendency),
            fractions: crate::model::SplitFractions {
                train: 0.7,
                validation: 0.15,
                test: 0.15,
            },
            seed: 1,
            features_on: FeatureGrasp::Executed,
            select: false,
        }
    }
}

impl AssistantModel {
    /// Trains an assistant model on the trials of one hand: a preference
    /// network with a feature normaliser fitted on the training split, SMU
    /// training, and the confidence calibrated on the validation split.
    /// Returns the model and its metrics on the held-out test split.
    ///
    /// `hand_name` is the [`Hand::name`](crate::kinematics::Hand::name) the model is for; `keep` selects the
    /// trials (e.g. `|t| t.hand == "three_finger"`). Works on simulated and
    /// on a lab's trials alike; `provenance` says which.
    ///
    /// # Errors
    /// The model crate's errors (too few trials, shapes) and
    /// [`AssistError::Setup`] when no trial is selected.
    pub fn train(
        trials: &crate::study::TrialSet,
        hand_name: &str,
        keep: impl FnMut(&crate::study::TrialRecord) -> bool,
        settings: &TrainSettings,
        provenance: impl Into<String>,
    ) -> Result<(Self, crate::model::Metrics)> {
        use crate::model::{Normaliser, PreferenceModel};
        if settings.select {
            let cfg = crate::model::SelectConfig::default().seed(settings.seed);
            return Self::train_selected(trials, hand_name, keep, settings, &cfg, provenance)
                .map(|(m, metrics, _)| (m, metrics));
        }
        let data = selected_trials(trials, keep)?;
        let split = data.split(settings.fractions, settings.seed);
        let normaliser = Normaliser::fit(&data.subset(&split.train)?)?;
        let initial = PreferenceModel::new(
            data.strategies(),
            data.features(),
            settings.hidden,
            settings.seed,
        )?
        .with_normaliser(Some(normaliser))?;
        let outcome = settings
            .smu
            .seed(settings.seed)
            .fit(&initial, &data, &split)?;
        let calibration = Calibration::fit(&outcome.model, &data.subset(&split.validation)?)?;
        let test = outcome.model.evaluate(&data.subset(&split.test)?)?;
        Ok((
            Self {
                format_version: ASSISTANT_MODEL_VERSION,
                hand: hand_name.to_owned(),
                strategies: trials.strategies.clone(),
                features: trials.features.clone(),
                features_on: settings.features_on,
                model: outcome.model,
                calibration,
                provenance: provenance.into(),
            },
            test,
        ))
    }
}

impl AssistantModel {
    /// Trains an assistant model whose family and regularisation are chosen
    /// by validation over whole commands: the trials are split by command
    /// (`settings.fractions`, `settings.seed`); [`crate::model::select()`]
    /// with `select` chooses on the training commands; the chosen family is
    /// fitted on them (SMU, where it applies, validating on whole training
    /// commands); the confidence is calibrated on the validation commands
    /// and the metrics are on the test commands, neither of which the
    /// selection or the fit saw. The provenance gets the choice and its
    /// reason appended. Returns the model, its test metrics and the
    /// selection (every candidate's inner-fold score).
    ///
    /// # Errors
    /// As [`AssistantModel::train`], and the selection's errors (too few
    /// commands for its folds).
    pub fn train_selected(
        trials: &crate::study::TrialSet,
        hand_name: &str,
        keep: impl FnMut(&crate::study::TrialRecord) -> bool,
        settings: &TrainSettings,
        select: &crate::model::SelectConfig,
        provenance: impl Into<String>,
    ) -> Result<(Self, crate::model::Metrics, crate::model::Selection)> {
        use crate::model::GroupBy;
        let data = selected_trials(trials, keep)?;
        let split = data.split_by_group(GroupBy::Command, settings.fractions, settings.seed);
        for (part, v) in [
            ("training", &split.train),
            ("validation", &split.validation),
        ] {
            if v.is_empty() {
                return Err(AssistError::Setup {
                    reason: format!("too few commands for a {part} part of whole commands"),
                });
            }
        }
        let selection = crate::model::select(&data, &split.train, select)?;
        let fitted = selection.fit(&data, &split.train)?;
        let calibration = Calibration::fit(&fitted.model, &data.subset(&split.validation)?)?;
        let test = if split.test.is_empty() {
            fitted.model.evaluate(&data.subset(&split.validation)?)?
        } else {
            fitted.model.evaluate(&data.subset(&split.test)?)?
        };
        let provenance = format!(
            "{}; selected {}: {}",
            provenance.into(),
            selection.family().describe(),
            selection.reason()
        );
        Ok((
            Self {
                format_version: ASSISTANT_MODEL_VERSION,
                hand: hand_name.to_owned(),
                strategies: trials.strategies.clone(),
                features: trials.features.clone(),
                features_on: settings.features_on,
                model: fitted.model,
                calibration,
                provenance,
            },
            test,
            selection,
        ))
    }
}

fn selected_trials(
    trials: &crate::study::TrialSet,
    keep: impl FnMut(&crate::study::TrialRecord) -> bool,
) -> Result<crate::model::RankingDataset> {
    let data = trials.to_dataset(keep).map_err(|e| AssistError::Setup {
        reason: e.to_string(),
    })?;
    if data.is_empty() {
        return Err(AssistError::Setup {
            reason: "no trials selected to train on".into(),
        });
    }
    Ok(data)
}

/// A model for a built-in robot hand trained by the paper's protocol (the
/// default SIMULATED study, [`TrainSettings::default`]: SMUWT on all tasks
/// of that hand's trials, a random 70/15/15 split of trials), with the
/// study's features on the `features_on` grasps: [`FeatureGrasp::Planned`]
/// gives the model of the paper's planned-grasp features a control loop
/// uses (its assistant settles nothing per cycle). About 1.5 s in a release
/// build. Returns the model and its metrics on the held-out test split.
/// The shipped models are chosen by [`train_simulated_selected`] instead
/// (issue 34).
///
/// # Errors
/// The study's and the training's errors (none for the built-in hands).
pub fn train_simulated(
    which: builtin::BuiltinHand,
    features_on: FeatureGrasp,
) -> Result<(AssistantModel, crate::model::Metrics)> {
    let settings = TrainSettings {
        features_on,
        ..TrainSettings::default()
    };
    simulated(which, &settings, None).map(|(m, metrics, _)| (m, metrics))
}

/// A model for a built-in robot hand as the shipped ones are trained
/// (issue 34): on the default SIMULATED study's trials of that hand, the
/// family and its regularisation chosen by [`crate::model::select()`] with
/// `select` (seeded with [`TrainSettings::default`]'s seed) by inner folds
/// of whole training commands, the split 70/15/15 by whole commands
/// ([`AssistantModel::train_selected`]): the returned test metrics are on
/// commands neither the selection nor the fit saw. The selection says what
/// it chose and why ([`crate::model::Selection::reason`], also in the
/// model's provenance). Takes the selection's fits: tens of seconds in a
/// release build with [`crate::model::SelectConfig::default`].
///
/// # Errors
/// The study's, the selection's and the training's errors.
pub fn train_simulated_selected(
    which: builtin::BuiltinHand,
    features_on: FeatureGrasp,
    select: &crate::model::SelectConfig,
) -> Result<(
    AssistantModel,
    crate::model::Metrics,
    crate::model::Selection,
)> {
    let settings = TrainSettings {
        features_on,
        select: true,
        ..TrainSettings::default()
    };
    let (m, metrics, selection) = simulated(which, &settings, Some(select))?;
    let selection = selection.ok_or_else(|| AssistError::Setup {
        reason: "the selection did not run".into(),
    })?;
    Ok((m, metrics, selection))
}

fn simulated(
    which: builtin::BuiltinHand,
    settings: &TrainSettings,
    select: Option<&crate::model::SelectConfig>,
) -> Result<(
    AssistantModel,
    crate::model::Metrics,
    Option<crate::model::Selection>,
)> {
    use crate::features::ExecutionSettings;
    use crate::study::simulate::SimulationConfig;
    let features_on = settings.features_on;
    let config = SimulationConfig {
        execution: ExecutionSettings {
            features_on,
            ..ExecutionSettings::default()
        },
        ..SimulationConfig::default()
    };
    let trials = config
        .simulate()
        .map_err(|e| AssistError::Setup {
            reason: e.to_string(),
        })?
        .trials;
    let hand = which.load()?;
    let keep = |t: &crate::study::TrialRecord| t.hand == which.id();
    match select {
        None => {
            let provenance = format!(
                "SMUWT (20 stages x 200 iterations) on the {} SIMULATED trials of all tasks, 70/15/15 split seed {}; {}. \
                 Regenerate: cargo run --release --example train_shipped_models -- --paper",
                which.id(),
                settings.seed,
                config.describe()
            );
            AssistantModel::train(&trials, hand.name(), keep, settings, provenance)
                .map(|(m, metrics)| (m, metrics, None))
        }
        Some(sc) => {
            let provenance = format!(
                "chosen by inner folds of whole commands on the {} SIMULATED trials of all tasks, \
                 70/15/15 split of whole commands seed {}; {}. \
                 Regenerate: cargo run --release --example train_shipped_models",
                which.id(),
                settings.seed,
                config.describe()
            );
            let sc = sc.clone().seed(settings.seed);
            AssistantModel::train_selected(&trials, hand.name(), keep, settings, &sc, provenance)
                .map(|(m, metrics, s)| (m, metrics, Some(s)))
        }
    }
}

/// The model shipped for a built-in robot hand, by hand name.
///
/// # Errors
/// [`AssistError::Setup`] for a hand without a shipped model.
pub fn shipped_model(hand_name: &str) -> Result<AssistantModel> {
    let text = match hand_name {
        n if n == builtin::three_finger()?.name() => SHIPPED_THREE_FINGER,
        n if n == builtin::two_finger()?.name() => SHIPPED_TWO_FINGER,
        other => {
            return Err(AssistError::Setup {
                reason: format!(
                    "no model is shipped for hand `{other}`: train one and pass it with AssistantBuilder::model"
                ),
            });
        }
    };
    AssistantModel::from_json(text)
}

/// The shipped model of the built-in 3-finger hand (trained on the
/// simulated study; `cargo run --release --example train_shipped_models`
/// regenerates it).
pub const SHIPPED_THREE_FINGER: &str = include_str!("../../models/three_finger.json");
/// The shipped model of the built-in 2-finger hand.
pub const SHIPPED_TWO_FINGER: &str = include_str!("../../models/two_finger.json");
