#![doc = include_str!("../README.md")]

pub mod error;
pub mod export;
pub mod picture;
pub mod shaded;

pub use error::{Result, VizError};

pub use export::{ExportMaterial, ExportSettings, SceneExport, TriangleMesh};
pub use picture::{Picture, Rgb};
pub use shaded::{
    CameraPreset, FINGER_COLOURS, FigureScene, LabelledScene, LinkColours, ShadedImage,
    ShadedRenderer, ShadedSettings,
};

/// The most used items of this crate.
pub mod prelude {
    pub use crate::{
        CameraPreset, ExportSettings, FigureScene, LinkColours, Picture, Rgb, SceneExport,
        ShadedRenderer, ShadedSettings,
    };
}
