//! Depth and silhouette images of a posed hand (optionally with the cup)
//! by ray casting: what the vision-based feature (O5) compares.
//!
//! # Camera
//!
//! A pinhole camera in the computer-vision convention: the camera frame
//! has z along the optical axis (forward), x to the right of the image and
//! y down. Pixel `(u, v)` (column, row; centres at integer coordinates)
//! looks along `((u - cx) / fx, (v - cy) / fy, 1)` in the camera frame.
//! The depth of a pixel is the z coordinate, in the camera frame, of the
//! first surface its ray meets (not the distance along the ray).
//!
//! Every primitive is intersected analytically (exact up to rounding);
//! shapes are moved into the camera frame once per image and rays that miss
//! a shape's bounding sphere skip it.

use parry3d_f64::math::{Mat3, Pose, Vector};
use serde::{Deserialize, Serialize};

use std::sync::Arc;

use super::cup::{CupGeometry, CupSolid};
use super::mesh::MeshObject;
use super::object::ObjectRef;
use super::primitive::Primitive;
use super::shapes::{PlacedShape, PosedHand};
use crate::check_pose;
use crate::error::{GeometryError, Result};

/// Pinhole intrinsics in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Intrinsics {
    /// Focal length along the image x axis (pixels).
    pub fx: f64,
    /// Focal length along the image y axis (pixels).
    pub fy: f64,
    /// Principal point, column.
    pub cx: f64,
    /// Principal point, row.
    pub cy: f64,
}

impl Intrinsics {
    /// Square pixels with a vertical field of view `fov_y` (radians) and the
    /// principal point at the image centre `((width - 1) / 2, (height - 1) / 2)`.
    ///
    /// # Errors
    /// [`GeometryError::InvalidSetting`] for a zero size or a field of view outside
    /// `(0, pi)`.
    pub fn from_fov(width: usize, height: usize, fov_y: f64) -> Result<Self> {
        check_size(width, height)?;
        if !(fov_y.is_finite() && fov_y > 0.0 && fov_y < std::f64::consts::PI) {
            return Err(GeometryError::InvalidSetting {
                field: "render.fov_y",
                reason: format!("{fov_y} must be in (0, pi)"),
            });
        }
        let f = 0.5 * height as f64 / (0.5 * fov_y).tan();
        Ok(Self {
            fx: f,
            fy: f,
            cx: 0.5 * (width as f64 - 1.0),
            cy: 0.5 * (height as f64 - 1.0),
        })
    }

    /// Checks that focal lengths are finite and positive and the principal
    /// point finite.
    ///
    /// # Errors
    /// [`GeometryError::InvalidSetting`] naming the field.
    pub fn validate(&self) -> Result<()> {
        for (field, v) in [("render.fx", self.fx), ("render.fy", self.fy)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(GeometryError::InvalidSetting {
                    field,
                    reason: format!("{v} must be finite and positive"),
                });
            }
        }
        for (field, v) in [("render.cx", self.cx), ("render.cy", self.cy)] {
            if !v.is_finite() {
                return Err(GeometryError::InvalidSetting {
                    field,
                    reason: format!("{v} is not finite"),
                });
            }
        }
        Ok(())
    }
}

/// The largest image side the renderer accepts.
pub const MAX_IMAGE_SIDE: usize = 8192;

fn check_size(width: usize, height: usize) -> Result<()> {
    for (field, v) in [("render.width", width), ("render.height", height)] {
        if v == 0 || v > MAX_IMAGE_SIDE {
            return Err(GeometryError::InvalidSetting {
                field,
                reason: format!("{v} must be in 1..={MAX_IMAGE_SIDE}"),
            });
        }
    }
    Ok(())
}

/// Image size and intrinsics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RenderSettings {
    /// Image width (columns).
    pub width: usize,
    /// Image height (rows).
    pub height: usize,
    /// Pinhole intrinsics.
    pub intrinsics: Intrinsics,
}

impl RenderSettings {
    /// A `width` x `height` image with a vertical field of view `fov_y`
    /// (see [`Intrinsics::from_fov`]).
    ///
    /// # Errors
    /// As [`Intrinsics::from_fov`].
    pub fn with_fov(width: usize, height: usize, fov_y: f64) -> Result<Self> {
        Ok(Self {
            width,
            height,
            intrinsics: Intrinsics::from_fov(width, height, fov_y)?,
        })
    }

    /// Checks the size and the intrinsics.
    ///
    /// # Errors
    /// [`GeometryError::InvalidSetting`] naming the field.
    pub fn validate(&self) -> Result<()> {
        check_size(self.width, self.height)?;
        self.intrinsics.validate()
    }
}

impl Default for RenderSettings {
    /// 64 x 64 pixels, 60° vertical field of view.
    fn default() -> Self {
        let f = 32.0 / (std::f64::consts::PI / 6.0).tan();
        Self {
            width: 64,
            height: 64,
            intrinsics: Intrinsics {
                fx: f,
                fy: f,
                cx: 31.5,
                cy: 31.5,
            },
        }
    }
}

/// A camera placed in the object frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Object-from-camera pose (camera frame: z forward, x right, y down).
    pub pose: Pose,
}

impl Camera {
    /// A camera at `eye` looking at `target`, with `up` (object frame)
    /// pointing up in the image.
    ///
    /// # Errors
    /// [`GeometryError::InvalidPose`] for non-finite input, `eye == target`, or
    /// `up` parallel to the viewing direction.
    pub fn look_at(eye: Vector, target: Vector, up: Vector) -> Result<Self> {
        let bad = |reason| GeometryError::InvalidPose {
            what: "camera",
            reason,
        };
        if !(eye.is_finite() && target.is_finite() && up.is_finite()) {
            return Err(bad("non-finite entries"));
        }
        let z = (target - eye)
            .try_normalize()
            .ok_or_else(|| bad("eye and target coincide"))?;
        let x = z
            .cross(up)
            .try_normalize()
            .ok_or_else(|| bad("up is parallel to the viewing direction"))?;
        let y = z.cross(x);
        let rot = parry3d_f64::math::Rotation::from_mat3(&Mat3::from_cols(x, y, z)).normalize();
        Ok(Self {
            pose: Pose::from_parts(eye, rot),
        })
    }
}

impl Camera {
    /// A camera on a sphere of radius `distance` around `target`, at
    /// `azimuth` (radians from +x about +z) and `elevation` (radians above
    /// the xy plane), looking at `target` with +z up in the image.
    ///
    /// # Errors
    /// [`GeometryError::InvalidPose`] for non-finite input, a non-positive distance
    /// or an elevation of ±pi/2 or beyond (the up direction is undefined).
    pub fn orbit(target: Vector, distance: f64, azimuth: f64, elevation: f64) -> Result<Self> {
        if !(distance.is_finite() && distance > 0.0) {
            return Err(GeometryError::InvalidPose {
                what: "camera",
                reason: "orbit distance must be finite and positive",
            });
        }
        if elevation.is_nan() || elevation.abs() >= 0.5 * std::f64::consts::PI - 1e-9 {
            return Err(GeometryError::InvalidPose {
                what: "camera",
                reason: "orbit elevation must be strictly between -pi/2 and pi/2",
            });
        }
        let dir = Vector::new(
            elevation.cos() * azimuth.cos(),
            elevation.cos() * azimuth.sin(),
            elevation.sin(),
        );
        Self::look_at(target + dir * distance, target, Vector::Z)
    }
}

/// What a pixel sees.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[repr(u8)]
pub enum PixelLabel {
    /// Nothing (no hit).
    #[default]
    Background = 0,
    /// A hand shape.
    Hand = 1,
    /// The object grasped: the cup, or a mesh object.
    Cup = 2,
    /// Another shape added to the scene.
    Other = 3,
}

/// A depth image with a label per pixel, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthImage {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Depth of each pixel (m, camera-frame z); `f64::INFINITY` for no hit.
    pub depth: Vec<f64>,
    /// What each pixel sees.
    pub labels: Vec<PixelLabel>,
}

impl DepthImage {
    /// The depth at column `u`, row `v`; `None` for no hit or outside the image.
    pub fn depth_at(&self, u: usize, v: usize) -> Option<f64> {
        if u >= self.width || v >= self.height {
            return None;
        }
        let d = self.depth[v * self.width + u];
        d.is_finite().then_some(d)
    }

    /// The label at column `u`, row `v` (background outside the image).
    pub fn label_at(&self, u: usize, v: usize) -> PixelLabel {
        if u >= self.width || v >= self.height {
            return PixelLabel::Background;
        }
        self.labels[v * self.width + u]
    }

    /// The silhouette: `true` where anything is hit.
    pub fn silhouette(&self) -> Vec<bool> {
        self.labels
            .iter()
            .map(|l| *l != PixelLabel::Background)
            .collect()
    }

    /// The silhouette of one label only (e.g. the hand without the cup).
    pub fn mask(&self, label: PixelLabel) -> Vec<bool> {
        self.labels.iter().map(|l| *l == label).collect()
    }

    /// The depth mapped to `[0, 1]` for image comparison (feature O5):
    /// 1 at `near` or closer, 0 at `far` or beyond and for background
    /// pixels, linear in between.
    ///
    /// # Errors
    /// [`GeometryError::InvalidSetting`] unless `0 <= near < far` are finite.
    pub fn normalised(&self, near: f64, far: f64) -> Result<Vec<f64>> {
        if !(near.is_finite() && far.is_finite() && near >= 0.0 && near < far) {
            return Err(GeometryError::InvalidSetting {
                field: "image.near/far",
                reason: format!("need 0 <= near < far, finite; got {near}, {far}"),
            });
        }
        let span = far - near;
        Ok(self
            .depth
            .iter()
            .map(|&d| {
                if d.is_finite() {
                    ((far - d) / span).clamp(0.0, 1.0)
                } else {
                    0.0
                }
            })
            .collect())
    }

    /// The number of pixels that hit something.
    pub fn hit_count(&self) -> usize {
        self.labels
            .iter()
            .filter(|l| **l != PixelLabel::Background)
            .count()
    }
}

// A scene holds one cup and a dozen primitives: boxing the cup would cost an
// indirection per ray for no memory worth saving.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub(crate) enum Solid {
    Primitive(Primitive),
    Cup(CupSolid),
    /// A closed mesh object (shared, not copied, by scenes and images).
    Mesh(Arc<MeshObject>),
}

impl PartialEq for Solid {
    /// Primitives and cups by value, meshes by identity.
    fn eq(&self, other: &Self) -> bool {
        match (self, other) {
            (Self::Primitive(a), Self::Primitive(b)) => a == b,
            (Self::Cup(a), Self::Cup(b)) => a == b,
            (Self::Mesh(a), Self::Mesh(b)) => Arc::ptr_eq(a, b),
            _ => false,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SceneItem {
    pub(crate) solid: Solid,
    /// Object-from-solid pose (identity for the cup).
    pub(crate) pose: Pose,
    pub(crate) label: PixelLabel,
    pub(crate) centre: Vector,
    pub(crate) radius: f64,
    pub(crate) name: &'static str,
}

/// The solids to render, in the object frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Scene {
    pub(crate) items: Vec<SceneItem>,
}

impl Scene {
    /// An empty scene.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds the primitives of a posed hand.
    ///
    /// # Errors
    /// [`GeometryError::InvalidPose`] for a non-finite shape pose,
    /// [`GeometryError::InvalidShape`] for an invalid primitive.
    pub fn add_hand(&mut self, hand: &PosedHand) -> Result<&mut Self> {
        for s in &hand.shapes {
            self.push(s, PixelLabel::Hand, "hand shape")?;
        }
        Ok(self)
    }

    /// Adds the cup (at the object-frame origin).
    pub fn add_cup(&mut self, cup: &CupGeometry) -> &mut Self {
        let s = cup.solid;
        self.items.push(SceneItem {
            solid: Solid::Cup(s),
            pose: Pose::IDENTITY,
            label: PixelLabel::Cup,
            centre: s.bounding_centre,
            radius: s.bounding_radius,
            name: "cup",
        });
        self
    }

    /// Adds the object (at the object-frame origin), labelled
    /// [`PixelLabel::Cup`] whichever it is: [`Scene::add_cup`] for the
    /// cup; a mesh is ray-cast exactly on its triangles.
    pub fn add_object<'a>(&mut self, object: impl Into<ObjectRef<'a>>) -> &mut Self {
        match object.into() {
            ObjectRef::Cup(c) => self.add_cup(c),
            ObjectRef::Mesh(m) => {
                let (centre, radius) = m.mesh().bounding_sphere();
                self.items.push(SceneItem {
                    solid: Solid::Mesh(m.shared_mesh()),
                    pose: Pose::IDENTITY,
                    label: PixelLabel::Cup,
                    centre,
                    radius: radius + 1e-9,
                    name: "mesh object",
                });
                self
            }
        }
    }

    /// Adds a primitive at `pose` (object-from-primitive), labelled
    /// [`PixelLabel::Other`].
    ///
    /// # Errors
    /// [`GeometryError::InvalidPose`], [`GeometryError::InvalidShape`].
    pub fn add_primitive(&mut self, pose: Pose, primitive: Primitive) -> Result<&mut Self> {
        self.push(
            &PlacedShape::new(pose, primitive, None),
            PixelLabel::Other,
            "shape",
        )?;
        Ok(self)
    }

    pub(crate) fn push(
        &mut self,
        s: &PlacedShape,
        label: PixelLabel,
        name: &'static str,
    ) -> Result<()> {
        check_pose(name, &s.pose)?;
        s.primitive.validate(name)?;
        self.items.push(SceneItem {
            solid: Solid::Primitive(s.primitive),
            pose: s.pose,
            label,
            centre: s.pose.translation,
            radius: s.primitive.bounding_radius(),
            name,
        });
        Ok(())
    }

    /// Adds a placed shape (object frame) with a pixel label; `what` names
    /// it in errors.
    ///
    /// # Errors
    /// [`GeometryError::InvalidPose`], [`GeometryError::InvalidShape`];
    /// nothing is added then.
    pub fn add_shape(
        &mut self,
        s: &PlacedShape,
        label: PixelLabel,
        what: &'static str,
    ) -> Result<&mut Self> {
        self.push(s, label, what)?;
        Ok(self)
    }

    /// Moves every item of `other` to the end of this scene, in order.
    pub fn append(&mut self, other: Scene) {
        self.items.extend(other.items);
    }

    /// The bounding sphere (centre, radius; object frame) of each item, in
    /// the order they were added.
    pub fn spheres(&self) -> Vec<(Vector, f64)> {
        self.items.iter().map(|i| (i.centre, i.radius)).collect()
    }

    /// The number of solids.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// Whether the scene has no solid.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }
}

/// One solid moved into the camera frame for an image.
pub(crate) struct Prepared {
    pub(crate) solid: Solid,
    /// Solid-from-camera rotation and the camera origin in the solid frame.
    pub(crate) rot: Mat3,
    pub(crate) origin: Vector,
    /// Bounding sphere in the camera frame.
    pub(crate) centre: Vector,
    pub(crate) radius: f64,
    pub(crate) label: PixelLabel,
    /// Index of the item in the scene.
    pub(crate) index: usize,
}

/// Checks the camera and moves every solid of `scene` into its frame,
/// nearest first (so a depth test skips more casts).
///
/// # Errors
/// [`GeometryError::InvalidPose`] for a bad camera pose;
/// [`GeometryError::CameraInsideObject`] when the camera is inside (or on) a
/// solid of the scene.
pub(crate) fn prepare(scene: &Scene, camera: &Camera) -> Result<Vec<Prepared>> {
    check_pose("camera", &camera.pose)?;
    let eye = camera.pose.translation;
    let cam_inv = camera.pose.inverse();
    let mut prepared = Vec::with_capacity(scene.items.len());
    for (index, it) in scene.items.iter().enumerate() {
        let inside = match &it.solid {
            Solid::Mesh(m) => {
                let d = m.signed_distance(eye).unwrap_or(f64::INFINITY);
                (d <= 0.0).then_some(d)
            }
            Solid::Primitive(p) => {
                let d = p.signed_distance_local(it.pose.inverse_transform_point(eye));
                (d <= 0.0).then_some(d)
            }
            Solid::Cup(c) => {
                let sp = c.surface_point(eye);
                (sp.distance <= 0.0).then_some(sp.distance)
            }
        };
        if let Some(distance) = inside {
            return Err(GeometryError::CameraInsideObject {
                object: it.name.to_owned(),
                position: eye.to_array(),
                distance,
            });
        }
        // solid-from-camera
        let sc = it.pose.inverse() * camera.pose;
        prepared.push(Prepared {
            solid: it.solid.clone(),
            rot: Mat3::from_quat(sc.rotation),
            origin: sc.translation,
            centre: cam_inv.transform_point(it.centre),
            radius: it.radius,
            label: it.label,
            index,
        });
    }
    prepared
        .sort_by(|a, b| (a.centre.length() - a.radius).total_cmp(&(b.centre.length() - b.radius)));
    Ok(prepared)
}

/// A ray caster with fixed settings; the per-pixel ray directions are
/// computed once, and so are the casts of the last object seen (the cup or
/// a mesh, which stays where it is while the hand moves: a feature's
/// images of one object from one camera cast the object once).
#[derive(Debug)]
pub struct Renderer {
    settings: RenderSettings,
    pub(crate) dirs: Vec<Vector>,
    /// The per-pixel casts of one object, prepared as in its key.
    object_casts: std::sync::Mutex<Option<Arc<ObjectCasts>>>,
}

impl Clone for Renderer {
    fn clone(&self) -> Self {
        Self {
            settings: self.settings,
            dirs: self.dirs.clone(),
            object_casts: std::sync::Mutex::new(None),
        }
    }
}

impl PartialEq for Renderer {
    /// The settings (the kept casts are a cache).
    fn eq(&self, other: &Self) -> bool {
        self.settings == other.settings && self.dirs == other.dirs
    }
}

/// What [`Renderer::cast`] computes of an object for each pixel without
/// knowing the depth so far: whether the ray meets the bounding sphere,
/// the sphere's nearest depth along it, and the object's own cast.
#[derive(Debug)]
struct ObjectCasts {
    /// The object as prepared (solid, pose in the camera frame, sphere).
    solid: Solid,
    rot: Mat3,
    origin: Vector,
    centre: Vector,
    radius: f64,
    /// Per pixel of the sphere's window (row-major in it): the sphere's
    /// nearest depth (NaN where the ray misses the sphere) and the cast
    /// (NaN for none).
    window: (usize, usize, usize, usize),
    near: Vec<f64>,
    t: Vec<f64>,
}

impl ObjectCasts {
    fn fits(&self, p: &Prepared) -> bool {
        self.solid == p.solid
            && self.rot == p.rot
            && self.origin == p.origin
            && self.centre == p.centre
            && self.radius == p.radius
    }
}

/// What [`Renderer::surface_hits`] found at each pixel (row-major, the
/// renderer's width times height).
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceHits {
    /// Depth of the first hit along the pixel's ray, as the depth image's
    /// (`f64::INFINITY` for none).
    pub depth: Vec<f64>,
    /// The scene item hit (in the order the items were added), `None` for
    /// none.
    pub item: Vec<Option<usize>>,
    /// The outward unit surface normal at the hit, in the camera frame
    /// (zero for none).
    pub normal: Vec<Vector>,
}

impl Renderer {
    /// A renderer for the given settings.
    ///
    /// # Errors
    /// As [`RenderSettings::validate`].
    pub fn new(settings: RenderSettings) -> Result<Self> {
        settings.validate()?;
        let k = settings.intrinsics;
        let mut dirs = Vec::with_capacity(settings.width * settings.height);
        for v in 0..settings.height {
            for u in 0..settings.width {
                dirs.push(Vector::new(
                    (u as f64 - k.cx) / k.fx,
                    (v as f64 - k.cy) / k.fy,
                    1.0,
                ));
            }
        }
        Ok(Self {
            settings,
            dirs,
            object_casts: std::sync::Mutex::new(None),
        })
    }

    /// The settings.
    pub fn settings(&self) -> &RenderSettings {
        &self.settings
    }

    /// The pixel columns `u0..u1` and rows `v0..v1` whose rays may meet
    /// the sphere (camera frame): the projection of a box around it when it
    /// lies in front of the camera, the whole image otherwise.
    pub(crate) fn pixel_window(&self, c: Vector, r: f64) -> (usize, usize, usize, usize) {
        let (w, h) = (self.settings.width, self.settings.height);
        let full = (0, w, 0, h);
        let (zn, zf) = (c.z - r, c.z + r);
        if zn <= 1e-9 * r.max(1e-300) || !zn.is_finite() {
            return full;
        }
        let k = self.settings.intrinsics;
        let ratio = |a: f64| [a / zn, a / zf];
        let range = |lo: f64, hi: f64, f: f64, cc: f64, n: usize| {
            let (a, b) = (ratio(lo), ratio(hi));
            let min = a[0].min(a[1]).min(b[0]).min(b[1]);
            let max = a[0].max(a[1]).max(b[0]).max(b[1]);
            let p0 = (f * min + cc).floor() - 1.0;
            let p1 = (f * max + cc).ceil() + 2.0;
            let clamp = |x: f64| x.clamp(0.0, n as f64) as usize;
            (clamp(p0), clamp(p1))
        };
        let (u0, u1) = range(c.x - r, c.x + r, k.fx, k.cx, w);
        let (v0, v1) = range(c.y - r, c.y + r, k.fy, k.cy, h);
        (u0, u1, v0, v1)
    }

    /// Renders `scene` seen from `camera`.
    ///
    /// # Errors
    /// [`GeometryError::InvalidPose`] for a bad camera pose;
    /// [`GeometryError::CameraInsideObject`] when the camera is inside (or on) a
    /// solid of the scene.
    pub fn render(&self, scene: &Scene, camera: &Camera) -> Result<DepthImage> {
        let prepared = prepare(scene, camera)?;
        let (depth, hits) = self.cast(&prepared);
        let labels = hits
            .iter()
            .map(|&h| {
                prepared
                    .get(h as usize)
                    .map_or(PixelLabel::Background, |p| p.label)
            })
            .collect();
        Ok(DepthImage {
            width: self.settings.width,
            height: self.settings.height,
            depth,
            labels,
        })
    }

    /// Casts every pixel's ray against `scene` seen from `camera` and
    /// reports, per pixel (row-major), what a shading renderer needs: the
    /// depth of the first hit along the ray (`f64::INFINITY` for none), the
    /// index of the scene item hit in the order it was added (`None` for
    /// none) and the outward surface normal there, in the camera frame.
    ///
    /// # Errors
    /// As [`Renderer::render`].
    pub fn surface_hits(&self, scene: &Scene, camera: &Camera) -> Result<SurfaceHits> {
        let prepared = prepare(scene, camera)?;
        let (depth, hits) = self.cast(&prepared);
        let mut item = vec![None; depth.len()];
        let mut normal = vec![Vector::ZERO; depth.len()];
        for i in 0..depth.len() {
            let Some(p) = prepared.get(hits[i] as usize) else {
                continue;
            };
            let dl = p.rot * self.dirs[i];
            let local = p.origin + dl * depth[i];
            let n_local = match &p.solid {
                Solid::Primitive(prim) => prim.normal_local(local),
                Solid::Cup(cup) => cup.surface_point(local).normal,
                Solid::Mesh(m) => m.normal_near(local),
            };
            // camera-from-solid rotation: the transpose of solid-from-camera
            normal[i] = Mat3::transpose(&p.rot) * n_local;
            item[i] = Some(p.index);
        }
        Ok(SurfaceHits {
            depth,
            item,
            normal,
        })
    }

    /// Casts every pixel's ray against the prepared solids: the depth of
    /// the first hit (`f64::INFINITY` for none) and the index into
    /// `prepared` of the solid hit (`u32::MAX` for none).
    pub(crate) fn cast(&self, prepared: &[Prepared]) -> (Vec<f64>, Vec<u32>) {
        let n = self.dirs.len();
        let mut depth = vec![f64::INFINITY; n];
        let mut hits = vec![u32::MAX; n];
        for (k, p) in prepared.iter().enumerate() {
            if !matches!(p.solid, Solid::Primitive(_)) {
                // an object: its casts are the same whatever is in front,
                // so they are kept (the same steps as below, in order)
                let c = self.object_casts_of(p);
                let (u0, u1, v0, v1) = c.window;
                let mut w = 0;
                for v in v0..v1 {
                    for u in u0..u1 {
                        let i = v * self.settings.width + u;
                        let (near, t) = (c.near[w], c.t[w]);
                        w += 1;
                        if near.is_nan() || near >= depth[i] {
                            continue;
                        }
                        if t < depth[i] {
                            depth[i] = t;
                            hits[i] = k as u32;
                        }
                    }
                }
                continue;
            }
            let (u0, u1, v0, v1) = self.pixel_window(p.centre, p.radius);
            let r2 = p.radius * p.radius;
            let c2 = p.centre.length_squared();
            for v in v0..v1 {
                for u in u0..u1 {
                    let i = v * self.settings.width + u;
                    let Some(near) = self.sphere_near(p, i, r2, c2) else {
                        continue;
                    };
                    if near >= depth[i] {
                        continue;
                    }
                    if let Some(t) = Self::solid_cast(p, self.dirs[i])
                        && t < depth[i]
                    {
                        depth[i] = t;
                        hits[i] = k as u32;
                    }
                }
            }
        }
        (depth, hits)
    }

    /// The nearest possible depth along pixel `i`'s ray of `p`'s bounding
    /// sphere (`r2`, `c2`: its radius and its centre's distance squared);
    /// `None` when the ray misses it.
    #[inline]
    fn sphere_near(&self, p: &Prepared, i: usize, r2: f64, c2: f64) -> Option<f64> {
        let d = self.dirs[i];
        let d2 = d.length_squared();
        let cd = p.centre.dot(d);
        // perpendicular distance of the centre from the ray's line
        let perp2 = c2 - cd * cd / d2;
        if perp2 > r2 || (cd < 0.0 && c2 > r2) {
            return None;
        }
        Some((cd - (r2 - perp2).max(0.0).sqrt() * d2.sqrt()) / d2)
    }

    /// The depth at which the ray along `d` (camera frame) enters `p`.
    #[inline]
    fn solid_cast(p: &Prepared, d: Vector) -> Option<f64> {
        let dl = p.rot * d;
        match &p.solid {
            Solid::Primitive(s) => s.cast_local(p.origin, dl),
            Solid::Cup(c) => c.cast(p.origin, dl),
            Solid::Mesh(m) => m.cast_ray(p.origin, dl),
        }
    }

    /// The kept casts of the object `p`, made now if the kept ones are of
    /// another object or pose.
    fn object_casts_of(&self, p: &Prepared) -> Arc<ObjectCasts> {
        if let Ok(kept) = self.object_casts.lock()
            && let Some(c) = kept.as_ref()
            && c.fits(p)
        {
            return Arc::clone(c);
        }
        let window = self.pixel_window(p.centre, p.radius);
        let (u0, u1, v0, v1) = window;
        let r2 = p.radius * p.radius;
        let c2 = p.centre.length_squared();
        let cells = (u1 - u0) * (v1 - v0);
        let (mut near, mut t) = (Vec::with_capacity(cells), Vec::with_capacity(cells));
        for v in v0..v1 {
            for u in u0..u1 {
                let i = v * self.settings.width + u;
                match self.sphere_near(p, i, r2, c2) {
                    None => {
                        near.push(f64::NAN);
                        t.push(f64::NAN);
                    }
                    Some(n) => {
                        near.push(n);
                        t.push(Self::solid_cast(p, self.dirs[i]).unwrap_or(f64::NAN));
                    }
                }
            }
        }
        let made = Arc::new(ObjectCasts {
            solid: p.solid.clone(),
            rot: p.rot,
            origin: p.origin,
            centre: p.centre,
            radius: p.radius,
            window,
            near,
            t,
        });
        if let Ok(mut kept) = self.object_casts.lock() {
            *kept = Some(Arc::clone(&made));
        }
        made
    }
}

/// Renders `scene` from `camera` with `settings` (builds a [`Renderer`]).
///
/// # Errors
/// As [`Renderer::new`] and [`Renderer::render`].
pub fn render_image(
    settings: &RenderSettings,
    scene: &Scene,
    camera: &Camera,
) -> Result<DepthImage> {
    Renderer::new(*settings)?.render(scene, camera)
}
