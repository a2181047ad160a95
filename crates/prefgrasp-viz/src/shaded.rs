//! Shaded pictures of posed hands and the cup for figures: the same exact
//! ray casts as the depth renderer ([`prefgrasp_geometry::render`]), with a colour per
//! hand link, Lambert shading from the analytic surface normals, dark
//! silhouette and crease edges, and markers on the contacts of the
//! executed grasp.
//!
//! This is for people to look at, not the O5 feature image (which stays
//! [`prefgrasp_geometry::Renderer`]'s depth image).
//!
//! # Shading
//!
//! A pixel whose ray first meets a solid of colour `c` at a point of unit
//! outward normal `n` (camera frame) is
//! `c * (ambient + (1 - ambient) * max(0, n · l))`, channel by channel,
//! rounded, where `l` is the unit direction toward the light
//! ([`ShadedSettings::light`], camera frame). Pixels that hit nothing are
//! the background colour.
//!
//! # Edges
//!
//! A hit pixel is an edge pixel when, within [`ShadedSettings::edge_width`]
//! pixels along a row or column, a pixel sees the background, another part
//! (a hand link or the cup) that lies farther away, or the same part with a
//! depth more than [`ShadedSettings::crease`] (relative) farther: the
//! outlines of links and of the cup, the rim in front of the cavity. Edge
//! pixels take [`ShadedSettings::edge_colour`].
//!
//! # Contacts
//!
//! Points added with [`FigureScene::add_contacts`] are drawn after the
//! edges as discs of [`ShadedSettings::contact_radius`] pixels with a dark
//! outline where they are visible (no surface in front of them by more
//! than 3 mm), and as rings where a finger or the cup hides them.

use parry3d_f64::math::Vector;
use prefgrasp_kinematics::Hand;
use serde::{Deserialize, Serialize};

use crate::error::{Result, VizError};
use crate::picture::{Picture, Rgb};
use prefgrasp_geometry::CupGeometry;
use prefgrasp_geometry::ObjectRef;
use prefgrasp_geometry::Primitive;
use prefgrasp_geometry::render::{Camera, Intrinsics, PixelLabel, RenderSettings, Renderer, Scene};
use prefgrasp_geometry::{PlacedShape, PosedHand};

/// Settings of the shaded renderer.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShadedSettings {
    /// Image width (columns).
    pub width: usize,
    /// Image height (rows).
    pub height: usize,
    /// Vertical field of view (radians, in `(0, pi)`).
    pub fov_y: f64,
    /// Direction toward the light in the camera frame (x right, y down,
    /// z forward); normalised when used, must not be zero.
    pub light: [f64; 3],
    /// The share of a colour a surface keeps when facing away from the
    /// light, in `[0, 1]`.
    pub ambient: f64,
    /// The colour of pixels that hit nothing.
    pub background: Rgb,
    /// Whether to draw silhouette and crease edges.
    pub edges: bool,
    /// Edge thickness (pixels, at least 1).
    pub edge_width: usize,
    /// The colour of edges.
    pub edge_colour: Rgb,
    /// A depth step within one part larger than this share of the depth
    /// is drawn as an edge (a crease), e.g. the rim in front of the cavity.
    pub crease: f64,
    /// Radius of the contact markers (pixels).
    pub contact_radius: f64,
    /// The colour of the contact markers.
    pub contact_colour: Rgb,
}

impl Default for ShadedSettings {
    /// 640 x 480, 40° vertical field of view, the light above and to the
    /// left of the camera, 30 % ambient, white background, 1-pixel dark
    /// edges with 4 % creases, 7.5-pixel magenta contact markers.
    fn default() -> Self {
        Self {
            width: 640,
            height: 480,
            fov_y: 40f64.to_radians(),
            light: [-0.35, -0.6, -1.0],
            ambient: 0.3,
            background: Rgb::WHITE,
            edges: true,
            edge_width: 1,
            edge_colour: Rgb::new(35, 35, 40),
            crease: 0.04,
            contact_radius: 7.5,
            contact_colour: Rgb::new(230, 0, 126),
        }
    }
}

impl ShadedSettings {
    /// The default settings at another size; the contact markers scale
    /// with the height (7.5 pixels at 480 rows, at least 3).
    pub fn with_size(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            contact_radius: (height as f64 / 64.0).max(3.0),
            ..Self::default()
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`VizError::InvalidSetting`] naming the field (`render.width`,
    /// `render.fov_y`, `shaded.light`, ...).
    pub fn validate(&self) -> Result<()> {
        Intrinsics::from_fov(self.width, self.height, self.fov_y)?;
        let bad = |field: &'static str, reason: String| VizError::InvalidSetting { field, reason };
        let l = Vector::from_array(self.light);
        if !(l.is_finite() && l.length() > 1e-12) {
            return Err(bad(
                "shaded.light",
                format!("{:?} must be finite and non-zero", self.light),
            ));
        }
        if !(self.ambient.is_finite() && (0.0..=1.0).contains(&self.ambient)) {
            return Err(bad(
                "shaded.ambient",
                format!("{} must be in [0, 1]", self.ambient),
            ));
        }
        if self.edge_width == 0 || self.edge_width > 64 {
            return Err(bad(
                "shaded.edge_width",
                format!("{} must be in 1..=64", self.edge_width),
            ));
        }
        if !(self.crease.is_finite() && self.crease > 0.0) {
            return Err(bad(
                "shaded.crease",
                format!("{} must be finite and positive", self.crease),
            ));
        }
        if !(self.contact_radius.is_finite() && self.contact_radius >= 0.0) {
            return Err(bad(
                "shaded.contact_radius",
                format!("{} must be finite and >= 0", self.contact_radius),
            ));
        }
        Ok(())
    }

    /// The pinhole settings of the ray casts.
    ///
    /// # Errors
    /// As [`RenderSettings::with_fov`].
    pub fn render_settings(&self) -> Result<RenderSettings> {
        Ok(RenderSettings::with_fov(
            self.width,
            self.height,
            self.fov_y,
        )?)
    }
}

/// Where the camera looks from, relative to the scene's bounding sphere.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CameraPreset {
    /// The paper's view of the grasps: from between +x and -y (azimuth
    /// -45° about the object z axis, from +x) and 30° above, +z up; the
    /// handle (+x for the default cup) shows on the right.
    #[default]
    ThreeQuarter,
    /// Straight down the object z axis, +x to the right and +y up.
    Top,
    /// Level with the object, from -y: +x to the right, +z up.
    Side,
}

impl CameraPreset {
    /// Every preset.
    pub const ALL: [CameraPreset; 3] = [
        CameraPreset::ThreeQuarter,
        CameraPreset::Top,
        CameraPreset::Side,
    ];

    /// A camera of this preset that sees the whole sphere of `centre` and
    /// `radius` (object frame) in an image of vertical field of view
    /// `fov_y` and `aspect` = width / height, with a 5 % margin.
    ///
    /// # Errors
    /// [`VizError::InvalidPose`] (`camera`) for a non-finite centre,
    /// a non-positive radius, or a field of view or aspect that is not
    /// finite and positive.
    pub fn camera(self, centre: Vector, radius: f64, fov_y: f64, aspect: f64) -> Result<Camera> {
        let bad = |reason| VizError::InvalidPose {
            what: "camera",
            reason,
        };
        if !(centre.is_finite() && radius.is_finite() && radius > 0.0) {
            return Err(bad("framed sphere must be finite with a positive radius"));
        }
        if !(fov_y.is_finite()
            && fov_y > 0.0
            && fov_y < std::f64::consts::PI
            && aspect.is_finite()
            && aspect > 0.0)
        {
            return Err(bad("field of view and aspect must be finite and positive"));
        }
        let half_x = ((0.5 * fov_y).tan() * aspect).atan();
        let half = (0.5 * fov_y).min(half_x);
        let distance = 1.05 * radius / half.sin();
        Ok(match self {
            CameraPreset::ThreeQuarter => {
                Camera::orbit(centre, distance, (-45f64).to_radians(), 30f64.to_radians())
            }
            CameraPreset::Top => Camera::look_at(centre + Vector::Z * distance, centre, Vector::Y),
            CameraPreset::Side => Camera::orbit(centre, distance, -0.5 * std::f64::consts::PI, 0.0),
        }?)
    }
}

impl CameraPreset {
    /// A camera of this preset that sees every sphere `(centre, radius)`
    /// (object frame) in an image of vertical field of view `fov_y` and
    /// `aspect` = width / height, as tightly as the view direction allows
    /// (the spheres' extent across the image decides the distance, with a
    /// 5 % margin), the spheres' image-plane extent centred.
    ///
    /// # Errors
    /// [`VizError::InvalidPose`] (`camera`) for no sphere, a
    /// non-finite centre, a negative or non-finite radius, or a field of
    /// view or aspect that is not finite and positive.
    pub fn frame_spheres(
        self,
        spheres: &[(Vector, f64)],
        fov_y: f64,
        aspect: f64,
    ) -> Result<Camera> {
        let bad = |reason| VizError::InvalidPose {
            what: "camera",
            reason,
        };
        if spheres.is_empty() {
            return Err(bad("nothing to frame"));
        }
        if spheres
            .iter()
            .any(|(c, r)| !(c.is_finite() && r.is_finite() && *r >= 0.0))
        {
            return Err(bad("framed spheres must be finite with radii >= 0"));
        }
        // the preset's orientation
        let rot = self.camera(Vector::ZERO, 1.0, fov_y, aspect)?.pose.rotation;
        let inv = rot.inverse();
        let local: Vec<(Vector, f64)> = spheres.iter().map(|(c, r)| (inv * *c, *r)).collect();
        let span = |k: usize| {
            let lo = local
                .iter()
                .map(|(c, r)| c[k] - r)
                .fold(f64::INFINITY, f64::min);
            let hi = local
                .iter()
                .map(|(c, r)| c[k] + r)
                .fold(f64::NEG_INFINITY, f64::max);
            (lo, hi)
        };
        let ((x0, x1), (y0, y1), (z0, z1)) = (span(0), span(1), span(2));
        let target = Vector::new(0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * (z0 + z1));
        let ty = (0.5 * fov_y).tan() / 1.05;
        let tx = (0.5 * fov_y).tan() * aspect / 1.05;
        // camera at target - d z: each sphere within the image's frustum
        let mut d = 0.0_f64;
        for (c, r) in &local {
            let rel = *c - target;
            // a sphere at depth d + rel.z fits when its centre's offset
            // plus its radius (widened for the frustum's slant) is inside
            let gx = (rel.x.abs() + r * (1.0 + tx * tx).sqrt()) / tx;
            let gy = (rel.y.abs() + r * (1.0 + ty * ty).sqrt()) / ty;
            d = d.max(gx.max(gy) - rel.z).max(r - rel.z + 1e-3);
        }
        let eye_local = target - Vector::Z * d;
        Ok(Camera {
            pose: parry3d_f64::math::Pose::from_parts(rot * eye_local, rot),
        })
    }
}

/// The colour of every link of a hand (by link index), for
/// [`FigureScene::add_hand`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LinkColours {
    /// One colour per link (index into the hand model's links).
    pub links: Vec<Rgb>,
    /// The colour of shapes whose link is unknown or out of range.
    pub default: Rgb,
}

/// Colours of the fingers of [`LinkColours::by_finger`], in finger order
/// (the Okabe-Ito palette, distinguishable with colour vision deficiency):
/// orange, bluish green, sky blue, reddish purple, yellow, vermilion.
pub const FINGER_COLOURS: [Rgb; 6] = [
    Rgb::new(230, 159, 0),
    Rgb::new(0, 158, 115),
    Rgb::new(86, 180, 233),
    Rgb::new(204, 121, 167),
    Rgb::new(240, 228, 66),
    Rgb::new(213, 94, 0),
];

impl LinkColours {
    /// Every link in one colour.
    pub fn uniform(colour: Rgb) -> Self {
        Self {
            links: Vec::new(),
            default: colour,
        }
    }

    /// The palm (links no finger moves) in `palm`, each finger in its
    /// colour of [`FINGER_COLOURS`] (by finger order), its links lighter
    /// from proximal to distal so that phalanges stand apart.
    pub fn by_finger(hand: &Hand, palm: Rgb) -> Self {
        let owner = hand.joint_owners();
        let model = &hand.model;
        let links = (0..model.links().len())
            .map(|i| {
                let chain = model.chain_to(i);
                let finger = chain.iter().rev().find_map(|&j| owner[j]);
                match finger {
                    None => palm,
                    Some(f) => {
                        let depth = chain.iter().filter(|&&j| owner[j] == Some(f)).count();
                        let base = FINGER_COLOURS[f % FINGER_COLOURS.len()];
                        base.mix(Rgb::WHITE, 0.28 * depth.saturating_sub(1) as f64)
                    }
                }
            })
            .collect();
        Self {
            links,
            default: palm,
        }
    }

    /// The colour of a shape of link `link`.
    pub fn of(&self, link: Option<usize>) -> Rgb {
        link.and_then(|l| self.links.get(l).copied())
            .unwrap_or(self.default)
    }
}

/// What the shaded renderer draws: coloured solids (hand links, the cup,
/// other primitives) and contact points.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FigureScene {
    scene: Scene,
    colours: Vec<Rgb>,
    parts: Vec<u32>,
    next_part: u32,
    contacts: Vec<Vector>,
}

impl FigureScene {
    /// An empty scene.
    pub fn new() -> Self {
        Self::default()
    }

    /// A grasp's scene: the posed hand coloured by finger in shades of
    /// `colour` ([`LinkColours::by_finger`]), the object in `object_colour`
    /// and the contact points (what every grasp picture draws).
    ///
    /// # Errors
    /// As [`FigureScene::add_hand`] and [`FigureScene::add_contacts`].
    pub fn of_grasp<'a>(
        posed: &PosedHand,
        hand: &Hand,
        colour: Rgb,
        object: impl Into<ObjectRef<'a>>,
        object_colour: Rgb,
        contacts: &[Vector],
    ) -> Result<Self> {
        let mut scene = Self::new();
        scene.add_hand(posed, &LinkColours::by_finger(hand, colour))?;
        scene.add_object(object, object_colour);
        scene.add_contacts(contacts)?;
        Ok(scene)
    }

    /// Adds the shapes of a posed hand, coloured by link (each link is one
    /// part for the edges).
    ///
    /// # Errors
    /// [`VizError::InvalidPose`] (`hand shape`) for a NaN, infinite or
    /// non-unit shape pose; [`VizError::Geometry`] for an invalid
    /// primitive. Nothing is added then.
    pub fn add_hand(&mut self, hand: &PosedHand, colours: &LinkColours) -> Result<&mut Self> {
        let mut scratch = Scene::new();
        for s in &hand.shapes {
            scratch.add_shape(s, PixelLabel::Hand, "hand shape")?;
        }
        self.scene.append(scratch);
        let base = self.next_part;
        let mut max_link = 0;
        for s in &hand.shapes {
            self.colours.push(colours.of(s.link));
            let link = s.link.map_or(0, |l| l as u32 + 1);
            max_link = max_link.max(link);
            self.parts.push(base + link);
        }
        self.next_part = base + max_link + 1;
        Ok(self)
    }

    /// Adds the cup (at the object-frame origin) in `colour`.
    pub fn add_cup(&mut self, cup: &CupGeometry, colour: Rgb) -> &mut Self {
        self.scene.add_cup(cup);
        self.colours.push(colour);
        self.parts.push(self.next_part);
        self.next_part += 1;
        self
    }

    /// Adds the object (the cup or a mesh, [`Scene::add_object`]) in
    /// `colour`.
    pub fn add_object<'a>(&mut self, object: impl Into<ObjectRef<'a>>, colour: Rgb) -> &mut Self {
        self.scene.add_object(object);
        self.colours.push(colour);
        self.parts.push(self.next_part);
        self.next_part += 1;
        self
    }

    /// Adds a primitive at `pose` (object-from-primitive) in `colour`.
    ///
    /// # Errors
    /// [`VizError::Geometry`] for an invalid pose or primitive.
    pub fn add_primitive(
        &mut self,
        pose: parry3d_f64::math::Pose,
        primitive: Primitive,
        colour: Rgb,
    ) -> Result<&mut Self> {
        self.scene.add_shape(
            &PlacedShape::new(pose, primitive, None),
            PixelLabel::Other,
            "shape",
        )?;
        self.colours.push(colour);
        self.parts.push(self.next_part);
        self.next_part += 1;
        Ok(self)
    }

    /// Adds contact points (object frame) to mark, e.g. the contacts of a
    /// settled grasp (`prefgrasp_grasp::SettleReport::contacts`).
    ///
    /// # Errors
    /// [`VizError::NonFinitePoint`] (`contact point`) for a NaN or
    /// infinite coordinate; nothing is added then.
    pub fn add_contacts(&mut self, points: &[Vector]) -> Result<&mut Self> {
        if points.iter().any(|p| !p.is_finite()) {
            return Err(VizError::NonFinitePoint {
                what: "contact point",
            });
        }
        self.contacts.extend_from_slice(points);
        Ok(self)
    }

    /// The contact points to mark.
    pub fn contacts(&self) -> &[Vector] {
        &self.contacts
    }

    /// The number of solids.
    pub fn len(&self) -> usize {
        self.scene.len()
    }

    /// Whether the scene has no solid.
    pub fn is_empty(&self) -> bool {
        self.scene.is_empty()
    }

    /// The bounding sphere (centre, radius; object frame) of every solid.
    pub fn spheres(&self) -> Vec<(Vector, f64)> {
        self.scene.spheres()
    }

    /// A sphere (centre, radius; object frame) containing every solid's
    /// bounding sphere; `None` for an empty scene.
    pub fn bounding_sphere(&self) -> Option<(Vector, f64)> {
        let items = self.scene.spheres();
        if items.is_empty() {
            return None;
        }
        let lo = items
            .iter()
            .map(|&(c, r)| c - Vector::splat(r))
            .fold(Vector::INFINITY, Vector::min);
        let hi = items
            .iter()
            .map(|&(c, r)| c + Vector::splat(r))
            .fold(Vector::NEG_INFINITY, Vector::max);
        let c = 0.5 * (lo + hi);
        let r = items
            .iter()
            .map(|&(ci, ri)| (ci - c).length() + ri)
            .fold(0.0, f64::max);
        Some((c, r))
    }
}

/// A shaded picture with what each pixel saw.
#[derive(Debug, Clone, PartialEq)]
pub struct ShadedImage {
    /// The picture.
    pub picture: Picture,
    /// Depth of each pixel (m, camera-frame z), `f64::INFINITY` for none;
    /// row-major.
    pub depth: Vec<f64>,
    /// Whether each pixel was drawn as an edge; row-major.
    pub edges: Vec<bool>,
}

/// One column of [`ShadedRenderer::panel_grid`].
#[derive(Debug, Clone, Copy)]
pub struct LabelledScene<'a> {
    /// What the column shows.
    pub scene: &'a FigureScene,
    /// The swatch beside the title (e.g. `prefgrasp_control::strategy::strategy_colour`).
    pub colour: Rgb,
    /// The first line above the column.
    pub title: &'a str,
    /// The second line.
    pub subtitle: &'a str,
}

/// A shaded ray caster with fixed settings.
#[derive(Debug, Clone, PartialEq)]
pub struct ShadedRenderer {
    settings: ShadedSettings,
    caster: Renderer,
    light: Vector,
}

impl ShadedRenderer {
    /// A renderer for the given settings.
    ///
    /// # Errors
    /// As [`ShadedSettings::validate`]: [`VizError::InvalidSetting`]
    /// naming the field, e.g. `render.width` for a zero-size image.
    pub fn new(settings: ShadedSettings) -> Result<Self> {
        settings.validate()?;
        let caster = Renderer::new(settings.render_settings()?)?;
        Ok(Self {
            light: Vector::from_array(settings.light).normalize(),
            settings,
            caster,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &ShadedSettings {
        &self.settings
    }

    /// A camera of `preset` that frames the whole scene
    /// ([`CameraPreset::frame_spheres`] on the solids' bounding spheres).
    ///
    /// # Errors
    /// [`VizError::InvalidPose`] (`camera`) for an empty scene (nothing
    /// to frame).
    pub fn frame(&self, preset: CameraPreset, scene: &FigureScene) -> Result<Camera> {
        let s = &self.settings;
        preset.frame_spheres(&scene.spheres(), s.fov_y, s.width as f64 / s.height as f64)
    }

    /// Scenes side by side, a column each and a row per view, every panel
    /// of a row seen through the same camera (framing the solids of all
    /// the scenes, so that sizes compare across columns); above each
    /// column its colour swatch, title and second line, below the grid a
    /// caption. The figure of the quickstart and `custom_object` examples.
    ///
    /// # Errors
    /// [`VizError::InvalidSetting`] for no panels or no views;
    /// [`VizError::InvalidPose`] (`camera`) when the scenes hold
    /// nothing to frame; the errors of [`ShadedRenderer::render`].
    pub fn panel_grid(
        &self,
        panels: &[LabelledScene<'_>],
        views: &[CameraPreset],
        caption: &str,
    ) -> Result<Picture> {
        if panels.is_empty() || views.is_empty() {
            return Err(VizError::InvalidSetting {
                field: "panel_grid",
                reason: format!(
                    "{} panels and {} views: at least one of each",
                    panels.len(),
                    views.len()
                ),
            });
        }
        let (w, h) = (self.settings.width, self.settings.height);
        let spheres: Vec<(Vector, f64)> = panels.iter().flat_map(|p| p.scene.spheres()).collect();
        let aspect = w as f64 / h as f64;
        let (header, footer) = (56, 30);
        let grid = h * views.len();
        let mut picture = Picture::new(w * panels.len(), header + grid + footer, Rgb::WHITE)?;
        let grey = Rgb::new(70, 70, 70);
        picture.draw_text(12, (header + grid + 6) as i64, caption, 2, grey);
        for (i, p) in panels.iter().enumerate() {
            let x = (i * w) as i64;
            for (k, view) in views.iter().enumerate() {
                let camera = view.frame_spheres(&spheres, self.settings.fov_y, aspect)?;
                let img = self.render(p.scene, &camera)?;
                picture.blit(&img.picture, x, (header + k * h) as i64);
            }
            picture.fill_rect(x + 12, 10, 16, 16, p.colour);
            picture.draw_text(x + 36, 10, p.title, 2, Rgb::BLACK);
            picture.draw_text(x + 36, 34, p.subtitle, 2, grey);
            if i > 0 {
                picture.fill_rect(x, 0, 2, header + grid, Rgb::new(200, 200, 200));
            }
        }
        Ok(picture)
    }

    /// Renders `scene` seen from `camera`.
    ///
    /// # Errors
    /// [`VizError::InvalidPose`] (`camera`) for a NaN, infinite or
    /// non-unit camera pose; [`VizError::Geometry`] (camera inside) when the
    /// camera is inside (or on) a solid of the scene.
    pub fn render(&self, scene: &FigureScene, camera: &Camera) -> Result<ShadedImage> {
        let s = &self.settings;
        let hits = self.caster.surface_hits(&scene.scene, camera)?;
        let depth = hits.depth;
        let (w, h) = (s.width, s.height);
        let mut picture = Picture::new(w, h, s.background)?;
        // the part of each pixel (u32::MAX: background)
        let mut part = vec![u32::MAX; w * h];
        let mut shade = vec![s.background; w * h];
        for i in 0..w * h {
            let Some(index) = hits.item[i] else {
                continue;
            };
            let lambert = hits.normal[i].dot(self.light).max(0.0);
            let f = s.ambient + (1.0 - s.ambient) * lambert;
            shade[i] = scene.colours[index].scaled(f);
            part[i] = scene.parts[index];
        }
        let mut edges = vec![false; w * h];
        if s.edges {
            let ew = s.edge_width as i64;
            for v in 0..h as i64 {
                for u in 0..w as i64 {
                    let i = v as usize * w + u as usize;
                    if part[i] == u32::MAX {
                        continue;
                    }
                    let di = depth[i];
                    let mut edge = false;
                    'around: for k in 1..=ew {
                        for (du, dv) in [(k, 0), (-k, 0), (0, k), (0, -k)] {
                            let (x, y) = (u + du, v + dv);
                            if x < 0 || y < 0 || x >= w as i64 || y >= h as i64 {
                                continue;
                            }
                            let j = y as usize * w + x as usize;
                            let dj = depth[j];
                            let step = dj - di;
                            let differs = if part[j] == u32::MAX {
                                true
                            } else if part[j] != part[i] {
                                step > 0.0
                            } else {
                                step > s.crease * di
                            };
                            if differs {
                                edge = true;
                                break 'around;
                            }
                        }
                    }
                    if edge {
                        edges[i] = true;
                        shade[i] = s.edge_colour;
                    }
                }
            }
        }
        for (i, c) in shade.into_iter().enumerate() {
            picture.set((i % w) as i64, (i / w) as i64, c);
        }
        // contact markers
        let k = self.caster.settings().intrinsics;
        let cam_inv = camera.pose.inverse();
        let r = s.contact_radius;
        if r > 0.0 {
            for c in &scene.contacts {
                let pc = cam_inv.transform_point(*c);
                if pc.z <= 1e-9 {
                    continue;
                }
                let (x, y) = (k.fx * pc.x / pc.z + k.cx, k.fy * pc.y / pc.z + k.cy);
                if !(x > -r && y > -r && x < w as f64 + r && y < h as f64 + r) {
                    continue;
                }
                let (ui, vi) = (x.round(), y.round());
                let seen = if ui >= 0.0 && vi >= 0.0 && (ui as usize) < w && (vi as usize) < h {
                    depth[vi as usize * w + ui as usize] >= pc.z - 0.003
                } else {
                    true
                };
                let ring = (0.3 * r).max(1.5);
                if seen {
                    picture.fill_disc(x, y, r, s.edge_colour);
                    picture.fill_disc(x, y, (r - ring * 0.6).max(1.0), s.contact_colour);
                } else {
                    picture.stroke_disc(x, y, r, ring, s.contact_colour);
                }
            }
        }
        Ok(ShadedImage {
            picture,
            depth,
            edges,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use parry3d_f64::math::Pose;

    fn sphere_scene(radius: f64, colour: Rgb) -> FigureScene {
        let mut s = FigureScene::new();
        s.add_primitive(Pose::IDENTITY, Primitive::Sphere { radius }, colour)
            .expect("sphere");
        s
    }

    #[test]
    fn sphere_pixels_have_the_analytic_lambert_intensity() {
        let settings = ShadedSettings {
            width: 101,
            height: 81,
            edges: false,
            ..ShadedSettings::default()
        };
        let r = ShadedRenderer::new(settings).expect("renderer");
        let colour = Rgb::new(200, 150, 100);
        let scene = sphere_scene(0.05, colour);
        let cam =
            Camera::look_at(Vector::new(0.0, -0.4, 0.0), Vector::ZERO, Vector::Z).expect("camera");
        let img = r.render(&scene, &cam).expect("render");
        let k = r.caster.settings().intrinsics;
        let light = Vector::from_array(settings.light).normalize();
        let mut checked = 0;
        for (u, v) in [(50, 40), (45, 35), (58, 44), (40, 40), (50, 30), (62, 37)] {
            // the ray of pixel (u, v) in the camera frame, and its exact hit
            let d = Vector::new((u as f64 - k.cx) / k.fx, (v as f64 - k.cy) / k.fy, 1.0);
            let o = Vector::new(0.0, 0.0, 0.4); // sphere centre, camera frame
            let (a, b, c) = (d.dot(d), d.dot(o), o.dot(o) - 0.05f64.powi(2));
            let disc = b * b - a * c;
            assert!(disc > 0.0, "pixel ({u}, {v}) must hit the sphere");
            let t = (b - disc.sqrt()) / a;
            let n = (d * t - o).normalize();
            let f = settings.ambient + (1.0 - settings.ambient) * n.dot(light).max(0.0);
            let want = colour.scaled(f);
            assert_eq!(img.picture.get(u, v), Some(want), "pixel ({u}, {v})");
            assert!((img.depth[v * 101 + u] - t).abs() < 1e-12);
            checked += 1;
        }
        assert_eq!(checked, 6);
        // a lit and an unlit pixel differ: the shading is not flat
        assert_ne!(img.picture.get(45, 35), img.picture.get(58, 44));
        assert_eq!(img.picture.get(0, 0), Some(Rgb::WHITE));
    }

    #[test]
    fn silhouette_edges_ring_the_sphere() {
        let settings = ShadedSettings {
            width: 121,
            height: 121,
            fov_y: 0.5,
            ..ShadedSettings::default()
        };
        let r = ShadedRenderer::new(settings).expect("renderer");
        let scene = sphere_scene(0.05, Rgb::new(90, 120, 200));
        let cam =
            Camera::look_at(Vector::new(0.0, -0.4, 0.0), Vector::ZERO, Vector::Z).expect("camera");
        let img = r.render(&scene, &cam).expect("render");
        let k = r.caster.settings().intrinsics;
        // projected radius of the silhouette (pixels)
        let rho = k.fy * 0.05 / (0.4f64.powi(2) - 0.05f64.powi(2)).sqrt();
        let (cx, cy) = (k.cx, k.cy);
        for v in 0..121usize {
            for u in 0..121usize {
                let dist = (u as f64 - cx).hypot(v as f64 - cy);
                let i = v * 121 + u;
                if dist < rho - 2.0 {
                    assert!(!img.edges[i], "interior pixel ({u}, {v}) is an edge");
                } else if dist > rho + 1.0 {
                    assert!(!img.edges[i], "background pixel ({u}, {v}) is an edge");
                }
            }
        }
        // along the row through the centre, the outermost hit pixels are edges
        let row = cy.round() as usize;
        let hits: Vec<usize> = (0..121)
            .filter(|&u| img.depth[row * 121 + u].is_finite())
            .collect();
        let (first, last) = (hits[0], hits[hits.len() - 1]);
        assert!(img.edges[row * 121 + first] && img.edges[row * 121 + last]);
        assert_eq!(img.picture.get(first, row), Some(settings.edge_colour));
        let edge_count = img.edges.iter().filter(|e| **e).count() as f64;
        let ring = 2.0 * std::f64::consts::PI * rho;
        assert!(
            edge_count > 0.6 * ring && edge_count < 1.6 * ring,
            "{edge_count} edge pixels for a ring of {ring}"
        );
    }

    #[test]
    fn bad_input_is_named() {
        let e = ShadedRenderer::new(ShadedSettings {
            width: 0,
            ..ShadedSettings::default()
        })
        .expect_err("zero width");
        assert!(e.to_string().contains("render.width"), "{e}");
        let r = ShadedRenderer::new(ShadedSettings::with_size(32, 24)).expect("renderer");
        let scene = sphere_scene(0.05, Rgb::BLACK);
        let inside =
            Camera::look_at(Vector::new(0.0, 0.01, 0.0), Vector::Y, Vector::Z).expect("camera");
        assert!(matches!(
            r.render(&scene, &inside),
            Err(VizError::Geometry(
                prefgrasp_geometry::GeometryError::CameraInsideObject { .. }
            ))
        ));
        let mut nan =
            Camera::look_at(Vector::new(0.0, -1.0, 0.0), Vector::ZERO, Vector::Z).expect("camera");
        nan.pose.translation.x = f64::NAN;
        // the depth pass (the geometry crate's renderer) names the camera
        let e = r.render(&scene, &nan).expect_err("a NaN camera");
        assert!(e.to_string().contains("camera"), "{e}");
        let mut s = FigureScene::new();
        let bad = Pose::from_translation(Vector::new(f64::NAN, 0.0, 0.0));
        let e = s
            .add_primitive(bad, Primitive::Sphere { radius: 0.1 }, Rgb::BLACK)
            .expect_err("a NaN pose");
        assert!(e.to_string().to_lowercase().contains("pose"), "{e}");
        assert!(s.add_contacts(&[Vector::new(0.0, f64::NAN, 0.0)]).is_err());
        assert!(s.is_empty() && s.contacts().is_empty());
        assert!(r.frame(CameraPreset::Top, &s).is_err());
    }

    #[test]
    fn presets_frame_the_scene_from_their_side() {
        let r = ShadedRenderer::new(ShadedSettings::with_size(64, 48)).expect("renderer");
        let scene = sphere_scene(0.05, Rgb::BLACK);
        for preset in CameraPreset::ALL {
            let cam = r.frame(preset, &scene).expect("camera");
            let forward = cam.pose.rotation * Vector::Z;
            let eye = cam.pose.translation;
            // looking at the centre from outside the sphere
            assert!(
                (forward.dot(-eye.normalize()) - 1.0).abs() < 1e-9,
                "{preset:?}"
            );
            assert!(eye.length() > 0.05);
            let img = r.render(&scene, &cam).expect("render");
            let hit = img.depth.iter().filter(|d| d.is_finite()).count();
            assert!(hit > 100, "{preset:?}: {hit} pixels");
            // nothing cut off at the image border
            for u in 0..64 {
                assert!(!img.depth[u].is_finite() && !img.depth[47 * 64 + u].is_finite());
            }
            match preset {
                CameraPreset::Top => assert!(eye.z > 0.99 * eye.length()),
                CameraPreset::Side => assert!(eye.z.abs() < 1e-9 && eye.y < 0.0),
                CameraPreset::ThreeQuarter => {
                    assert!(eye.x > 0.0 && eye.y < 0.0 && eye.z > 0.0)
                }
            }
        }
    }

    #[test]
    fn visible_contacts_are_marked() {
        let settings = ShadedSettings {
            width: 80,
            height: 80,
            ..ShadedSettings::default()
        };
        let r = ShadedRenderer::new(settings).expect("renderer");
        let mut scene = sphere_scene(0.05, Rgb::new(100, 100, 100));
        // the point of the sphere nearest the camera, and one behind it
        scene
            .add_contacts(&[Vector::new(0.0, -0.05, 0.0), Vector::new(0.03, 0.04, 0.0)])
            .expect("contacts");
        let cam =
            Camera::look_at(Vector::new(0.0, -0.4, 0.0), Vector::ZERO, Vector::Z).expect("camera");
        let img = r.render(&scene, &cam).expect("render");
        let k = r.caster.settings().intrinsics;
        let centre = (k.cx.round() as usize, k.cy.round() as usize);
        assert_eq!(
            img.picture.get(centre.0, centre.1),
            Some(settings.contact_colour)
        );
        // the hidden one is a ring: its centre keeps the sphere's shading
        let pc = cam
            .pose
            .inverse()
            .transform_point(Vector::new(0.03, 0.04, 0.0));
        let (x, y) = (k.fx * pc.x / pc.z + k.cx, k.fy * pc.y / pc.z + k.cy);
        assert_ne!(
            img.picture.get(x.round() as usize, y.round() as usize),
            Some(settings.contact_colour)
        );
        let ring_x = (x + settings.contact_radius - 0.5).round() as usize;
        assert_eq!(
            img.picture.get(ring_x, y.round() as usize),
            Some(settings.contact_colour)
        );
    }
}
