//! One settle of a plan ([`settle_from`], behind [`super::settle`],
//! [`super::settle_warm`] and [`super::settle_remembering`]) as a small
//! struct with one method per phase:
//!
//! 1. [`Settle::approach`]: the palm backs off along its normal until the
//!    approach's shapes are clear of the object;
//! 2. [`Scan::open_out`]: where each finger starts closing (open, or the
//!    most closed clear pose between the plan and open), backing the palm
//!    off further while a finger has none, from the memory's hint;
//! 3. [`Settle::close`]: each finger closes toward its planned closure by
//!    conservative advancement and stops at first contact;
//! 4. [`Settle::contacts`]: the executed hand's contacts, per finger and
//!    on the object;
//! 5. [`Scan::into_memory`]: what the next settle of a nearby plan reuses.

use std::cell::{Cell, RefCell};

use prefgrasp_geometry::queries::{contacts_within, hand_cup_contacts};
use prefgrasp_geometry::{Clearance, HandShapes, ObjectRef, PlacedShape, PosedHand};
use prefgrasp_kinematics::{Hand, HandConfiguration, Vector};

use super::{
    Approach, CARRIED, CERTIFY, CLEAR_MARGIN, Cert, EXACT_BELOW, FingerContact, FingerSettle,
    Reach, ScanMemory, SettleMemory, SettleReport, SettleSettings, SettledGrasp, SlotMemory,
    displacement,
};
use crate::error::{GraspError, Result};
use crate::placement::{
    FkBuffers, Parts, check_plan, joint_values, parts, place, place_subset, pose_hand, subset,
    sweep_speed_bound, translated,
};
use crate::quality::ContactPoint;

/// The settle of `planned` (module docs), from `memory` (`None`: cold).
pub(super) fn settle_from(
    hand: &Hand,
    shapes: &HandShapes,
    cup: ObjectRef<'_>,
    planned: &HandConfiguration,
    settings: &SettleSettings,
    memory: Option<&SettleMemory>,
) -> Result<(SettledGrasp, SettleMemory)> {
    let hint = memory
        .and_then(|m| m.retreat)
        .filter(|r| r.is_finite() && *r > 0.0);
    let carried = memory
        .and_then(|m| m.scan.as_ref())
        .filter(|m| m.open_samples == settings.open_samples && m.slots.len() == hand.fingers.len());
    let settle = Settle::new(hand, shapes, cup, planned, settings)?;
    let retreat = settle.approach()?;
    let scan = Scan::new(&settle, carried);
    let (retreat, starts) = scan.open_out(retreat, hint)?;
    let (executed, mut fingers, touching) = settle.close(retreat, &starts)?;
    let (max_penetration, contacts) = settle.contacts(&executed, &mut fingers, touching)?;
    let memory = scan.into_memory(retreat);
    Ok((
        SettledGrasp {
            configuration: executed,
            report: SettleReport {
                fingers,
                palm_retreat: retreat,
                max_penetration,
                planned_penetration: settle.planned_penetration,
                contacts,
            },
        },
        memory,
    ))
}

/// A finger that touched at the end of its closing, with its shapes then
/// (a later finger's closing may move them).
type Touching = (usize, Vec<PlacedShape>);

/// What every phase of one settle shares: the hand, the object, the plan
/// and the open hand at the plan.
struct Settle<'a> {
    hand: &'a Hand,
    shapes: &'a HandShapes,
    cup: ObjectRef<'a>,
    planned: &'a HandConfiguration,
    settings: &'a SettleSettings,
    /// Which finger each joint belongs to.
    owner: Vec<Option<usize>>,
    parts: Parts,
    oracle: Clearance<'a>,
    fk: FkBuffers,
    /// The plan with every finger open.
    open: HandConfiguration,
    planned_closures: Vec<f64>,
    planned_penetration: Option<f64>,
    /// The palm normal at the plan: the approach direction.
    normal: Vector,
    /// The open hand's shapes at no retreat: the hand at a retreat `r` is
    /// them translated by `-normal r` (forward kinematics once).
    open_placed: Vec<PlacedShape>,
    /// `0..` the number of shapes (a placed subset's own indices).
    local: Vec<usize>,
}

impl<'a> Settle<'a> {
    /// Checks the settings and the plan, and places the plan and the open
    /// hand at it.
    fn new(
        hand: &'a Hand,
        shapes: &'a HandShapes,
        cup: ObjectRef<'a>,
        planned: &'a HandConfiguration,
        settings: &'a SettleSettings,
    ) -> Result<Self> {
        settings.validate()?;
        check_plan(hand, shapes, planned)?;
        let owner = hand.joint_owners();
        let parts = parts(hand, shapes, &owner);
        let oracle = Clearance::new(cup);
        let fk = FkBuffers::new();
        let (planned_posed, _) = pose_hand(hand, shapes, planned)?;
        let planned_penetration = if settings.measure_plan {
            Some(hand_cup_contacts(cup, &planned_posed, 0.0)?.max_penetration)
        } else {
            None
        };
        let mut open = planned.clone();
        let mut planned_closures = Vec::with_capacity(hand.fingers.len());
        for f in &hand.fingers {
            planned_closures.push(f.closure(&planned.joints));
            let c0 = f.closure_limits.0.max(0.0);
            for j in &f.joints {
                open.joints[j.dof] = j.value(c0);
            }
        }
        let normal = planned_posed.palm_direction();
        let (open_placed, _) = place(hand, shapes, &retreated(&open, normal, 0.0))?;
        Ok(Self {
            hand,
            shapes,
            cup,
            planned,
            settings,
            owner,
            parts,
            oracle,
            fk,
            open,
            planned_closures,
            planned_penetration,
            normal,
            open_placed,
            local: (0..shapes.shapes.len()).collect(),
        })
    }

    /// The open hand backed off by `r` along the palm normal.
    fn at(&self, r: f64) -> HandConfiguration {
        retreated(&self.open, self.normal, r)
    }

    /// Phase 1: the palm's retreat along its normal until the approach's
    /// shapes ([`SettleSettings::approach`]) are clear: a bracket from 5 mm,
    /// doubling, then back toward the plan by conservative advancement (a
    /// translation by `d` brings no point nearer than `d`), bisecting where
    /// the clearance stops shrinking.
    fn approach(&self) -> Result<f64> {
        let approach_idx: Vec<usize> = match self.settings.approach {
            Approach::OpenHand => (0..self.shapes.shapes.len()).collect(),
            Approach::Palm => self.parts.palm_shapes.clone(),
        };
        let clear_at = |r: f64| -> Result<f64> {
            let placed = translated(&self.open_placed, -self.normal * r);
            Ok(self.oracle.group(&placed, &approach_idx, EXACT_BELOW)?)
        };
        if clear_at(0.0)? <= 0.0 {
            self.back_off(&approach_idx, clear_at)
        } else {
            Ok(0.0)
        }
    }

    /// [`Settle::approach`]'s search, from an overlapping plan.
    fn back_off(
        &self,
        approach_idx: &[usize],
        clear_at: impl Fn(f64) -> Result<f64>,
    ) -> Result<f64> {
        let settings = self.settings;
        let tol = settings.tolerance;
        let mut lo = 0.0;
        let mut hi = (5e-3_f64).min(settings.max_retreat);
        let mut d_hi = clear_at(hi)?;
        while d_hi <= 0.0 {
            if hi >= settings.max_retreat {
                let depth = hand_cup_contacts(
                    self.cup,
                    &subset(
                        &pose_hand(self.hand, self.shapes, &self.at(hi))?.0,
                        approach_idx,
                    ),
                    0.0,
                )?
                .max_penetration;
                return Err(GraspError::PalmCannotClear { retreat: hi, depth });
            }
            lo = hi;
            hi = (2.0 * hi).min(settings.max_retreat);
            d_hi = clear_at(hi)?;
        }
        let mut iterations = 0;
        while d_hi > 0.5 * tol && hi - lo > 0.25 * tol {
            iterations += 1;
            let step = d_hi - 0.25 * tol;
            let next = if iterations <= 8 && hi - step > lo {
                hi - step
            } else {
                0.5 * (lo + hi)
            };
            let d = clear_at(next)?;
            if d <= 0.0 {
                lo = next;
            } else {
                hi = next;
                d_hi = d;
            }
        }
        Ok(hi)
    }

    /// Phase 3: from the palm at `retreat`, each finger (from its start,
    /// `starts`) closes toward its planned closure by conservative
    /// advancement and stops at first contact. Returns the executed
    /// configuration, each finger's report (its contact filled in by
    /// [`Settle::contacts`]) and the fingers that touched.
    fn close(
        &self,
        retreat: f64,
        starts: &[f64],
    ) -> Result<(HandConfiguration, Vec<FingerSettle>, Vec<Touching>)> {
        let (hand, shapes, planned) = (self.hand, self.shapes, self.planned);
        let tol = self.settings.tolerance;
        let start = self.at(retreat);
        let (start_placed, start_poses) = place(hand, shapes, &start)?;
        let v_open = joint_values(hand, &start.joints);
        let mut target = start.clone();
        for f in &hand.fingers {
            for j in &f.joints {
                target.joints[j.dof] = planned.joints[j.dof];
            }
        }
        let v_target = joint_values(hand, &target.joints);
        let mut executed = start.clone();
        let mut reports: Vec<FingerSettle> = Vec::with_capacity(hand.fingers.len());
        let mut touching_at: Vec<Touching> = Vec::new();
        for (fi, f) in hand.fingers.iter().enumerate() {
            let idx = &self.parts.finger_shapes[fi];
            // speed bound L: for each moving joint, |Δq| times the reach of
            // the finger's shapes from it (triangle inequality along the
            // chain)
            let mut speed = 0.0_f64;
            for &si in idx {
                let bound = sweep_speed_bound(
                    hand,
                    shapes,
                    &start_poses,
                    &start_placed[si],
                    si,
                    &self.owner,
                    fi,
                    (&v_open, &v_target),
                );
                speed = speed.max(bound);
            }
            let config_at = |s: f64| {
                let mut c = executed.clone();
                for j in &f.joints {
                    let a = start.joints[j.dof];
                    c.joints[j.dof] = a + s * (planned.joints[j.dof] - a);
                }
                c
            };
            let clearance_at = |s: f64| -> Result<f64> {
                let placed = place_subset(
                    hand,
                    shapes,
                    &config_at(s),
                    idx,
                    &self.parts.finger_joints[fi],
                    &self.fk,
                )?;
                Ok(self
                    .oracle
                    .group(&placed, &self.local[..placed.len()], EXACT_BELOW)?)
            };
            let mut s = starts[fi];
            let mut steps = 0usize;
            let mut touching = false;
            if speed > 0.0 && !idx.is_empty() {
                // from a clear pose with clearance d (a lower bound), a step
                // of (d + h) / L, h = tol / 2, moves no point by more than
                // d + h: the finger may overlap by at most h after it (then
                // the contact is bracketed and bisected), and passes no
                // contact deeper than h / 2. It stops at a clearance below
                // h, so the true one is below h + the oracle's convergence
                // gap (5 µm, plus the wall prisms' error inside the cavity)
                // < tol.
                let h = 0.5 * tol;
                let mut d = clearance_at(s)?;
                loop {
                    if d <= h {
                        touching = true;
                        break;
                    }
                    if s >= 1.0 || steps >= self.settings.max_steps {
                        break;
                    }
                    steps += 1;
                    let next = (s + (d + h) / speed).min(1.0);
                    let d_next = clearance_at(next)?;
                    if d_next > 0.0 {
                        s = next;
                        d = d_next;
                        continue;
                    }
                    // bracketed: clear at s, overlapping at next
                    let (mut lo, mut hi) = (s, next);
                    let mut d_lo = d;
                    while d_lo > h && hi - lo > 1e-12 && steps < self.settings.max_steps {
                        steps += 1;
                        let mid = 0.5 * (lo + hi);
                        let dm = clearance_at(mid)?;
                        if dm > 0.0 {
                            lo = mid;
                            d_lo = dm;
                        } else {
                            hi = mid;
                        }
                    }
                    s = lo;
                    touching = d_lo <= h;
                    break;
                }
            } else {
                s = 1.0;
            }
            executed = config_at(s);
            // the finger's contact comes from the executed hand's contacts
            // (its shapes do not move after this), or from its own query if
            // a later finger moves them
            if touching {
                let (placed, _) = place(hand, shapes, &executed)?;
                touching_at.push((fi, idx.iter().map(|&i| placed[i]).collect::<Vec<_>>()));
            }
            reports.push(FingerSettle {
                contact: None,
                planned_closure: self.planned_closures[fi],
                closure: f.closure(&executed.joints),
                progress: s,
                steps,
            });
        }
        Ok((executed, reports, touching_at))
    }

    /// Phase 4: the executed hand's contacts: each touching finger's
    /// nearest (into `fingers`), and the object's contacts within the
    /// tolerance. Returns the deepest penetration and the contacts.
    fn contacts(
        &self,
        executed: &HandConfiguration,
        fingers: &mut [FingerSettle],
        touching_at: Vec<Touching>,
    ) -> Result<(f64, Vec<ContactPoint>)> {
        let tol = self.settings.tolerance;
        let (final_posed, _) = pose_hand(self.hand, self.shapes, executed)?;
        let final_contacts =
            contacts_within(self.cup, &final_posed, tol, false, Some(&self.oracle))?;
        for (fi, then) in touching_at {
            let idx = &self.parts.finger_shapes[fi];
            let f = &self.hand.fingers[fi];
            let unmoved = idx
                .iter()
                .zip(&then)
                .all(|(&i, s)| final_posed.shapes[i] == *s);
            let nearest = if unmoved {
                final_contacts
                    .contacts
                    .iter()
                    .filter(|c| idx.contains(&c.shape))
                    .min_by(|a, b| a.distance.total_cmp(&b.distance))
                    .copied()
            } else {
                let posed = PosedHand {
                    shapes: then,
                    palm: final_posed.palm,
                    fingertips: Vec::new(),
                };
                contacts_within(self.cup, &posed, tol, false, Some(&self.oracle))?
                    .contacts
                    .iter()
                    .min_by(|a, b| a.distance.total_cmp(&b.distance))
                    .copied()
            };
            fingers[fi].contact = nearest.map(|c| FingerContact {
                link: c.link.unwrap_or(f.tip_link),
                point: c.cup_point,
                normal: c.normal,
                distance: c.distance,
            });
        }
        let contacts = final_contacts
            .contacts
            .iter()
            .filter(|c| c.distance <= tol)
            .map(|c| ContactPoint {
                point: c.cup_point,
                normal: c.normal,
                patch: None,
                link: c.link,
            })
            .collect();
        Ok((final_contacts.max_penetration, contacts))
    }
}

/// `open` backed off by `r` along `normal`.
fn retreated(open: &HandConfiguration, normal: Vector, r: f64) -> HandConfiguration {
    let mut c = open.clone();
    c.base.translation -= normal * r;
    c
}

/// Phase 2's state: the open-out scan's poses of each finger at no retreat
/// (placed on first use), and what is known of each pose's clearance (slot
/// `open_samples` is the open pose). The hand at retreat `r` is the hand at
/// no retreat translated by `-normal r`, and separations and overlaps are
/// 1-Lipschitz in translation, so one answer holds for every retreat within
/// its certified radius, and the retreat searches (which ask each pose at
/// many nearby retreats) rarely query twice.
struct Scan<'s, 'a> {
    settle: &'s Settle<'a>,
    /// The previous settle's scan, if it fits this one.
    carried: Option<&'s ScanMemory>,
    /// [`SettleSettings::open_samples`].
    n: usize,
    /// The open hand at no retreat.
    base0: HandConfiguration,
    reach: Vec<Reach>,
    /// `finger_dofs[f][dof]`: whether finger `f` drives `dof`.
    finger_dofs: Vec<Vec<bool>>,
    /// Each finger's open shapes alone.
    open_fingers: Vec<Vec<PlacedShape>>,
    samples: RefCell<Vec<Vec<Option<Vec<PlacedShape>>>>>,
    known: RefCell<Vec<Vec<Vec<Cert>>>>,
    /// How far each pose's remembered certificates were carried over: 0 not
    /// yet, 1 with the joint-space bound (no placement), 2 with the placed
    /// shapes' bound as well.
    imported: RefCell<Vec<Vec<u8>>>,
    /// The joint-space bound each pose's certificates were carried with.
    cheap: RefCell<Vec<Vec<f64>>>,
    queries: Cell<usize>,
}

impl<'s, 'a> Scan<'s, 'a> {
    fn new(settle: &'s Settle<'a>, carried: Option<&'s ScanMemory>) -> Self {
        let hand = settle.hand;
        let n = settle.settings.open_samples;
        let fingers = hand.fingers.len();
        let base0 = settle.at(0.0);
        let reach = settle
            .parts
            .finger_shapes
            .iter()
            .map(|idx| Reach::of(hand, settle.shapes, idx))
            .collect();
        let finger_dofs = hand
            .fingers
            .iter()
            .map(|f| {
                let mut own = vec![false; base0.joints.len()];
                for j in &f.joints {
                    own[j.dof] = true;
                }
                own
            })
            .collect();
        let open_fingers = settle
            .parts
            .finger_shapes
            .iter()
            .map(|idx| idx.iter().map(|&i| settle.open_placed[i]).collect())
            .collect();
        Self {
            settle,
            carried,
            n,
            base0,
            reach,
            finger_dofs,
            open_fingers,
            samples: RefCell::new(vec![vec![None; n]; fingers]),
            known: RefCell::new(vec![vec![Vec::new(); n + 1]; fingers]),
            imported: RefCell::new(vec![vec![0u8; n + 1]; fingers]),
            cheap: RefCell::new(vec![vec![f64::INFINITY; n + 1]; fingers]),
            queries: Cell::new(0),
        }
    }

    /// `base` with finger `fi` moved a share `t` of the way to the plan.
    fn finger_at(&self, base: &HandConfiguration, fi: usize, t: f64) -> HandConfiguration {
        let mut c = base.clone();
        for j in &self.settle.hand.fingers[fi].joints {
            let a = base.joints[j.dof];
            c.joints[j.dof] = a + t * (self.settle.planned.joints[j.dof] - a);
        }
        c
    }

    /// The configuration of scan pose `slot` of finger `fi` (slot `n`:
    /// open).
    fn slot_config(&self, fi: usize, slot: usize) -> HandConfiguration {
        if slot == self.n {
            self.base0.clone()
        } else {
            self.finger_at(&self.base0, fi, (slot + 1) as f64 / self.n as f64)
        }
    }

    /// Value `dof` of [`Scan::slot_config`] without building it.
    fn slot_value(&self, fi: usize, slot: usize, dof: usize) -> f64 {
        let a = self.base0.joints[dof];
        if slot == self.n || !self.finger_dofs[fi][dof] {
            a
        } else {
            a + ((slot + 1) as f64 / self.n as f64) * (self.settle.planned.joints[dof] - a)
        }
    }

    /// Carries the remembered certificates of a pose over, less `moved`
    /// (replacing those carried before).
    fn carry(&self, fi: usize, slot: usize, old: &SlotMemory, moved: f64) {
        let mut k = self.known.borrow_mut();
        let certs = &mut k[fi][slot];
        certs.retain(|c| !c.carried);
        certs.extend(old.certs.iter().filter_map(|c| {
            let radius = c.radius - moved;
            (radius > 0.0).then_some(Cert {
                radius,
                carried: true,
                ..*c
            })
        }));
    }

    fn lookup(&self, fi: usize, slot: usize, r: f64) -> Option<bool> {
        self.known.borrow()[fi][slot]
            .iter()
            .rev()
            .find_map(|k| k.answer(self.settle.normal, r))
    }

    /// Whether scan pose `slot` of finger `fi` is clear of the object at
    /// retreat `r`: from the certified answers (remembered or this
    /// settle's) when one covers it, else by a query.
    fn clear_pose(&self, fi: usize, slot: usize, r: f64) -> Result<bool> {
        let settle = self.settle;
        let n = self.n;
        let old = self.carried.and_then(|m| m.slots[fi][slot].as_deref());
        // the remembered answers first, carried with the joint-space bound
        // of the pose's motion (no forward kinematics)
        if self.imported.borrow()[fi][slot] == 0 {
            self.imported.borrow_mut()[fi][slot] = 1;
            if let Some(old) = old {
                let moved = self.reach[fi].moved(&old.base, &old.dofs, &self.base0.base, |d| {
                    self.slot_value(fi, slot, d)
                });
                self.cheap.borrow_mut()[fi][slot] = moved;
                self.carry(fi, slot, old, moved);
            }
        }
        if let Some(clear) = self.lookup(fi, slot, r) {
            return Ok(clear);
        }
        // the pose placed, and the remembered answers carried with the
        // placed shapes' bound if it is the smaller
        if slot < n && self.samples.borrow()[fi][slot].is_none() {
            let placed = place_subset(
                settle.hand,
                settle.shapes,
                &self.slot_config(fi, slot),
                &settle.parts.finger_shapes[fi],
                &settle.parts.finger_joints[fi],
                &settle.fk,
            )?;
            self.samples.borrow_mut()[fi][slot] = Some(placed);
        }
        let cache = self.samples.borrow();
        let at_plan: &[PlacedShape] = match cache[fi].get(slot) {
            Some(Some(p)) => p,
            _ => &self.open_fingers[fi],
        };
        if self.imported.borrow()[fi][slot] == 1 {
            self.imported.borrow_mut()[fi][slot] = 2;
            if let Some(old) = old {
                let moved = displacement(&old.shapes, at_plan);
                if moved < self.cheap.borrow()[fi][slot] {
                    self.carry(fi, slot, old, moved);
                    if let Some(clear) = self.lookup(fi, slot, r) {
                        return Ok(clear);
                    }
                }
            }
        }
        self.queries.set(self.queries.get() + 1);
        let p = translated(at_plan, -settle.normal * r);
        let overlap = p
            .iter()
            .map(|s| settle.oracle.overlap_radius(s))
            .fold(0.0, f64::max);
        let (clear, radius) = if overlap > 0.0 {
            (false, overlap)
        } else {
            let b = settle.oracle.bound(&p, &settle.local[..p.len()], CERTIFY)?;
            (b > 0.0, (b - CLEAR_MARGIN).max(0.0))
        };
        self.known.borrow_mut()[fi][slot].push(Cert {
            r,
            t: settle.normal * r,
            clear,
            radius,
            carried: false,
        });
        Ok(clear)
    }

    /// Where each finger starts closing at retreat `r` (its share of the
    /// way from open to the plan: 0 when open is clear, else the most
    /// closed clear scan pose), or the first finger with no clear pose.
    fn starts_at(&self, r: f64) -> Result<std::result::Result<Vec<f64>, usize>> {
        let n = self.n;
        let mut out = Vec::with_capacity(self.settle.hand.fingers.len());
        for fi in 0..self.settle.parts.finger_shapes.len() {
            if self.clear_pose(fi, n, r)? {
                out.push(0.0);
                continue;
            }
            let mut found = None;
            for i in (0..n).rev() {
                if self.clear_pose(fi, i, r)? {
                    found = Some((i + 1) as f64 / n as f64);
                    break;
                }
            }
            match found {
                Some(t) => out.push(t),
                None => return Ok(Err(fi)),
            }
        }
        Ok(Ok(out))
    }

    /// Phase 2: the retreat (at least the palm's, `retreat`) and where each
    /// finger starts closing. A finger with no clear pose pushes the palm
    /// back: from the `hint`, if every finger has a clear pose there, walk
    /// down by a quarter of the tolerance, doubling, to the first retreat
    /// where one has none; else walk up from it the same way (the cold
    /// search steps up from the palm's retreat by 5 mm, doubling). Halving
    /// then resolves the bracket to the tolerance: the finger that needed
    /// the retreat rests within it of the object.
    fn open_out(&self, retreat: f64, hint: Option<f64>) -> Result<(f64, Vec<f64>)> {
        let settle = self.settle;
        let settings = settle.settings;
        let tol = settings.tolerance;
        if let Ok(v) = self.starts_at(retreat)? {
            return Ok((retreat, v));
        }
        let limit = settings.max_retreat.max(retreat);
        let mut lo = retreat;
        let mut step = 0.005;
        let mut from_hint = None;
        if let Some(h) = hint.filter(|&h| h > lo && h <= limit) {
            match self.starts_at(h)? {
                Ok(v) => {
                    let (mut hi, mut v_hi, mut d) = (h, v, 0.25 * tol);
                    loop {
                        let below = hi - d;
                        if below <= lo {
                            break;
                        }
                        match self.starts_at(below)? {
                            Err(_) => {
                                lo = below;
                                break;
                            }
                            Ok(w) => {
                                hi = below;
                                v_hi = w;
                                d *= 2.0;
                            }
                        }
                    }
                    from_hint = Some((hi, v_hi));
                }
                Err(_) => {
                    lo = h;
                    step = 0.25 * tol;
                }
            }
        }
        let found = loop {
            if let Some((h, v)) = from_hint.take() {
                break (h, v);
            }
            let hi = (lo + step).min(limit);
            match self.starts_at(hi)? {
                Ok(v) => break (hi, v),
                Err(fi) => {
                    if hi >= settings.max_retreat {
                        let (posed, _) = pose_hand(settle.hand, settle.shapes, &settle.at(hi))?;
                        let depth = hand_cup_contacts(
                            settle.cup,
                            &subset(&posed, &settle.parts.finger_shapes[fi]),
                            0.0,
                        )?
                        .max_penetration;
                        return Err(GraspError::FingerStartsInside {
                            finger: settle.hand.fingers[fi].name.clone(),
                            depth,
                        });
                    }
                    lo = hi;
                    step *= 2.0;
                }
            }
        };
        let (mut hi, mut v) = found;
        while hi - lo > 0.25 * tol {
            let mid = 0.5 * (lo + hi);
            match self.starts_at(mid)? {
                Ok(w) => {
                    hi = mid;
                    v = w;
                }
                Err(_) => lo = mid,
            }
        }
        Ok((hi, v))
    }

    /// Phase 5: what the next settle of a nearby plan may reuse: the
    /// retreat, and each scan pose tested, with its certificates (as
    /// translations: the next plan's palm normal differs), the widest
    /// first.
    fn into_memory(self, retreat: f64) -> SettleMemory {
        let n = self.n;
        let mut samples = self.samples.take();
        let known = self.known.take();
        let slots = known
            .into_iter()
            .enumerate()
            .map(|(fi, per_slot)| {
                per_slot
                    .into_iter()
                    .enumerate()
                    .map(|(slot, mut certs)| {
                        let shapes = if slot == n {
                            self.open_fingers[fi].clone()
                        } else {
                            match samples[fi][slot].take() {
                                Some(placed) => placed,
                                // not placed: its answers came from the
                                // memory, which stays the reference
                                None => {
                                    return self.carried.and_then(|m| m.slots[fi][slot].clone());
                                }
                            }
                        };
                        certs.retain(|c| c.radius > 0.0);
                        if certs.is_empty() {
                            return None;
                        }
                        certs.sort_by(|a, b| b.radius.total_cmp(&a.radius));
                        certs.truncate(CARRIED);
                        certs.iter_mut().for_each(|c| c.carried = true);
                        Some(std::sync::Arc::new(SlotMemory {
                            shapes,
                            base: self.base0.base,
                            dofs: self.reach[fi]
                                .dofs
                                .iter()
                                .map(|&(d, _)| self.slot_value(fi, slot, d))
                                .collect(),
                            certs,
                        }))
                    })
                    .collect()
            })
            .collect();
        SettleMemory {
            retreat: Some(retreat),
            scan: Some(ScanMemory {
                open_samples: n,
                slots,
            }),
            queries: self.queries.get(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use prefgrasp_geometry::{Cup, CupGeometry, ShapeSettings};
    use prefgrasp_kinematics::{GraspAttributes, LimitMode, builtin};

    const TOL: f64 = 1e-4;

    /// A side grasp of the default cup at azimuth `az`, the palm centre
    /// `off` from the body's axis, closures `c`.
    fn side_plan(hand: &Hand, az: f64, off: f64, c: f64) -> HandConfiguration {
        let out = Vector::new(az.cos(), az.sin(), 0.0);
        let a = GraspAttributes::new(-out, out * off + Vector::Z * 0.05, [c; 3]).expect("attrs");
        hand.configuration_from_attributes(&a, Vector::Z, LimitMode::Strict)
            .expect("reachable")
    }

    fn with<R>(plan_off: f64, f: impl FnOnce(&Settle<'_>) -> R) -> R {
        let hand = builtin::three_finger().expect("hand");
        let shapes = HandShapes::new(&hand, &ShapeSettings::default()).expect("shapes");
        let cup = CupGeometry::new(&Cup::default()).expect("cup");
        let planned = side_plan(&hand, 0.7, plan_off, 0.8);
        let settings = SettleSettings::default();
        let s = Settle::new(&hand, &shapes, (&cup).into(), &planned, &settings).expect("settle");
        f(&s)
    }

    /// Phase 1 alone: a palm planned inside the body backs off to the
    /// boundary (clear there, touching within the tolerance); a palm
    /// planned well clear stays.
    #[test]
    fn the_approach_backs_the_palm_off_to_the_boundary() {
        with(0.02, |s| {
            let r = s.approach().expect("approach");
            assert!(r > 0.0, "a palm inside the body must back off");
            let palm = &s.parts.palm_shapes;
            let at = |r: f64| translated(&s.open_placed, -s.normal * r);
            let d = s.oracle.group(&at(r), palm, EXACT_BELOW).expect("d");
            assert!(d > 0.0 && d <= TOL, "clearance {d} at the retreat {r}");
            let nearer = s.oracle.group(&at(r - TOL), palm, EXACT_BELOW).expect("d");
            assert!(nearer < d, "{nearer} at {} vs {d}", r - TOL);
        });
        with(0.2, |s| assert_eq!(s.approach().expect("approach"), 0.0));
    }

    /// Phase 2 alone: at the retreat it returns every finger's start pose
    /// is clear, and at the start just past it (a closed-er scan pose) a
    /// finger that did not start open is not.
    #[test]
    fn the_open_out_scan_starts_every_finger_clear() {
        with(0.05, |s| {
            let scan = Scan::new(s, None);
            let r0 = s.approach().expect("approach");
            let (r, starts) = scan.open_out(r0, None).expect("open out");
            assert!(r >= r0);
            assert_eq!(starts.len(), s.hand.fingers.len());
            for (fi, &t) in starts.iter().enumerate() {
                assert!((0.0..=1.0).contains(&t));
                let c = scan.finger_at(&s.at(r), fi, t);
                let placed = place(s.hand, s.shapes, &c).expect("placed").0;
                let d = s
                    .oracle
                    .group(&placed, &s.parts.finger_shapes[fi], EXACT_BELOW)
                    .expect("d");
                assert!(d > 0.0, "finger {fi} starts overlapping ({d}) at t {t}");
            }
            let memory = scan.into_memory(r);
            assert_eq!(memory.palm_retreat(), Some(r));
        });
    }

    /// Phase 3 alone: each finger closes no further than planned, and a
    /// finger reported touching rests within the tolerance of the object,
    /// clear of it.
    #[test]
    fn closing_stops_each_finger_at_first_contact() {
        with(0.05, |s| {
            let r0 = s.approach().expect("approach");
            let scan = Scan::new(s, None);
            let (r, starts) = scan.open_out(r0, None).expect("open out");
            let (executed, fingers, touching) = s.close(r, &starts).expect("close");
            assert!(!touching.is_empty(), "a side grasp at 5 cm touches");
            let placed = place(s.hand, s.shapes, &executed).expect("placed").0;
            for (fi, f) in fingers.iter().enumerate() {
                assert!(f.closure <= f.planned_closure + 1e-9);
                assert!(f.progress >= starts[fi] && f.progress <= 1.0);
                let d = s
                    .oracle
                    .group(&placed, &s.parts.finger_shapes[fi], EXACT_BELOW)
                    .expect("d");
                if touching.iter().any(|(t, _)| *t == fi) {
                    assert!(d > 0.0 && d <= TOL, "finger {fi}: clearance {d}");
                } else {
                    assert!(d > 0.0, "finger {fi} overlaps ({d})");
                    assert_eq!(f.progress, 1.0, "an untouched finger closes to its plan");
                }
            }
            let mut fingers = fingers;
            let (depth, contacts) = s
                .contacts(&executed, &mut fingers, touching)
                .expect("contacts");
            assert!(depth <= TOL, "penetration {depth}");
            assert!(!contacts.is_empty());
        });
    }
}
