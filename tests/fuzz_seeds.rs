//! The seed corpora of the fuzz targets (`fuzz/`), written from the real
//! files: the built-in and example hands, the shipped models, the built-in
//! Gaussian task models, a quick simulated study's trials, the trial examples
//! of `docs/data-format.md`, small OBJ and STL meshes, and the URDF corpus when
//! `PREFGRASP_URDF_CORPUS` names it (read by path, never copied into the
//! repository). Every seed must load: a seed that does not is a broken
//! example or a broken loader.
//!
//! `fuzz/run` calls this with `PREFGRASP_FUZZ_SEEDS=fuzz/seeds`; without it
//! the seeds go to a scratch folder under `target/`.

use std::path::{Path, PathBuf};

use prefgrasp::AssistantModel;
use prefgrasp::assistant::{SHIPPED_THREE_FINGER, SHIPPED_TWO_FINGER};
use prefgrasp::control::cup::{CupModels, CupTaskData};
use prefgrasp::control::gaussian::GaussianTaskModel;
use prefgrasp::control::samples::GraspSamples;
use prefgrasp::geometry::{MeshObject, MeshSettings};
use prefgrasp::kinematics::{Hand, builtin};
use prefgrasp::model::PreferenceModel;
use prefgrasp::study::{ExperimentConfig, SimulationConfig, StudyConfig, TrialSet};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn read(path: impl AsRef<Path>) -> String {
    let path = root().join(path);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

struct Seeds {
    dir: PathBuf,
    written: usize,
}

impl Seeds {
    fn write(&mut self, target: &str, name: &str, bytes: &[u8]) {
        let dir = self.dir.join(target);
        std::fs::create_dir_all(&dir).expect("seed folder");
        std::fs::write(dir.join(name), bytes).expect("write seed");
        self.written += 1;
    }
}

/// The fenced blocks of `lang` in a markdown text.
fn fenced<'a>(md: &'a str, lang: &str) -> Vec<&'a str> {
    let open = format!("```{lang}\n");
    let mut out = Vec::new();
    let mut rest = md;
    while let Some(start) = rest.find(&open) {
        let body = &rest[start + open.len()..];
        let end = body.find("```").expect("a closed block");
        out.push(&body[..end]);
        rest = &body[end..];
    }
    out
}

#[test]
fn every_seed_of_the_fuzz_targets_loads() {
    let dir = match std::env::var_os("PREFGRASP_FUZZ_SEEDS") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("fuzz_seeds"),
    };
    let mut seeds = Seeds { dir, written: 0 };

    // Hands: the built-in ones and the example's four-finger hand.
    let four = (
        read("examples/hands/four_finger.urdf"),
        read("examples/hands/four_finger.toml"),
    );
    let hands: Vec<(&str, &str, &str)> = vec![
        ("human", builtin::HUMAN_URDF, builtin::HUMAN_DESCRIPTION),
        (
            "three_finger",
            builtin::THREE_FINGER_URDF,
            builtin::THREE_FINGER_DESCRIPTION,
        ),
        (
            "two_finger",
            builtin::TWO_FINGER_URDF,
            builtin::TWO_FINGER_DESCRIPTION,
        ),
        ("four_finger", &four.0, &four.1),
    ];
    for (pick, (name, urdf, toml)) in hands.iter().enumerate() {
        Hand::from_strs(urdf, toml).unwrap_or_else(|e| panic!("{name}: {e}"));
        seeds.write("urdf_model", &format!("{name}.urdf"), urdf.as_bytes());
        // hand_description: a byte picking the built-in URDF, then the TOML
        // (the four-finger description goes with any of them: it exercises
        // the consistency checks).
        let mut desc = vec![pick as u8];
        desc.extend_from_slice(toml.as_bytes());
        seeds.write("hand_description", &format!("{name}.bin"), &desc);
        let mut both = urdf.as_bytes().to_vec();
        both.push(0);
        both.extend_from_slice(toml.as_bytes());
        seeds.write("hand", &format!("{name}.bin"), &both);
    }
    // Real hands' URDFs, read by path (they do not all load: some use
    // features we reject by name; a seed need not be valid to be useful).
    if let Some(corpus) = std::env::var_os("PREFGRASP_URDF_CORPUS") {
        let mut paths: Vec<PathBuf> = std::fs::read_dir(&corpus)
            .expect("PREFGRASP_URDF_CORPUS is a folder")
            .map(|e| e.expect("entry").path())
            .filter(|p| p.extension().is_some_and(|e| e == "urdf"))
            .collect();
        paths.sort();
        for p in paths {
            let text = std::fs::read(&p).expect("read corpus URDF");
            let name = p.file_name().expect("name").to_string_lossy().into_owned();
            seeds.write("urdf_model", &format!("corpus_{name}"), &text);
        }
    }

    // The shipped models and their networks.
    for (name, text) in [
        ("three_finger", SHIPPED_THREE_FINGER),
        ("two_finger", SHIPPED_TWO_FINGER),
    ] {
        let m = AssistantModel::from_json(text).expect("shipped model");
        seeds.write("assistant_model", &format!("{name}.json"), text.as_bytes());
        let net = m.model.to_json().expect("network JSON");
        PreferenceModel::from_json(&net).expect("network reads back");
        seeds.write("preference_model", &format!("{name}.json"), net.as_bytes());
    }

    // The built-in Gaussian task models (robot and intent).
    let cup = CupModels::builtin().expect("built-in cup models");
    for (name, m) in [("robot", &cup.robot), ("intent", &cup.intent)] {
        let text = serde_json::to_string_pretty(m).expect("Gaussian JSON");
        let back: GaussianTaskModel = serde_json::from_str(&text).expect("Gaussian reads back");
        assert_eq!(&back, m);
        seeds.write("gaussian_model", &format!("{name}.json"), text.as_bytes());
    }

    // Grasp sample files: the built-in cup's generators, a few grasps of
    // them, in both forms.
    let samples = GraspSamples::from_cup(&CupTaskData::default(), 3, 1).expect("cup samples");
    let csv = samples.to_csv().expect("samples CSV");
    assert_eq!(
        GraspSamples::from_csv(&csv, None).expect("CSV reads"),
        samples
    );
    seeds.write("grasp_samples", "cup.csv", csv.as_bytes());
    let json = samples.to_json().expect("samples JSON");
    assert_eq!(
        GraspSamples::from_json(&json, None).expect("JSON reads"),
        samples
    );
    seeds.write("grasp_samples", "cup.json", json.as_bytes());

    // Trials: the documented examples and a quick simulated study's output
    // (a few trials of it: small seeds mutate faster).
    let md = read("docs/data-format.md");
    let (json, csv) = (fenced(&md, "json"), fenced(&md, "csv"));
    assert!(
        !json.is_empty() && !csv.is_empty(),
        "docs/data-format.md examples"
    );
    for (i, j) in json.iter().enumerate() {
        TrialSet::from_json(j).unwrap_or_else(|e| panic!("docs JSON example {i}: {e}"));
        seeds.write("trial_json", &format!("docs_{i}.json"), j.as_bytes());
    }
    for (i, c) in csv.iter().enumerate() {
        TrialSet::from_csv(c).unwrap_or_else(|e| panic!("docs CSV example {i}: {e}"));
        seeds.write("trial_csv", &format!("docs_{i}.csv"), c.as_bytes());
    }
    let sim = SimulationConfig::quick().simulate().expect("quick study");
    for n in [1, 4] {
        let mut set = sim.trials.clone();
        set.trials.truncate(n);
        let j = set.to_json().expect("trial JSON");
        assert_eq!(TrialSet::from_json(&j).expect("trial JSON reads"), set);
        seeds.write("trial_json", &format!("simulated_{n}.json"), j.as_bytes());
        let c = set.to_csv();
        // CSV carries the planned grasp and the features, not the executed
        // grasp (docs/data-format.md)
        let mut planned_only = set.clone();
        for t in &mut planned_only.trials {
            for p in &mut t.proposals {
                p.executed = None;
            }
        }
        assert_eq!(
            TrialSet::from_csv(&c).expect("trial CSV reads"),
            planned_only
        );
        seeds.write("trial_csv", &format!("simulated_{n}.csv"), c.as_bytes());
    }

    // Study configs: empty, the defaults, the quick settings.
    let configs = [
        ("empty", "{}".to_owned()),
        (
            "default",
            serde_json::to_string_pretty(&StudyConfig::default()).expect("config JSON"),
        ),
        (
            "quick",
            serde_json::to_string_pretty(&StudyConfig {
                simulation: SimulationConfig::quick(),
                experiment: ExperimentConfig::quick(),
            })
            .expect("config JSON"),
        ),
    ];
    for (name, text) in configs {
        StudyConfig::from_json(&text).unwrap_or_else(|e| panic!("config {name}: {e}"));
        seeds.write("study_config", &format!("{name}.json"), text.as_bytes());
    }

    // Meshes: a cube of quads and a tetrahedron as OBJ, the tetrahedron as
    // ASCII and binary STL.
    let cube_obj = "o cube\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
                    f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 3 4 8 7\nf 1 5 8 4\nf 2 3 7 6\n";
    let tet_obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
    let tet: [[[f32; 3]; 3]; 4] = [
        [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]],
        [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
        [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]],
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    ];
    let mut ascii = String::from("solid tet\n");
    let mut binary = vec![0u8; 80];
    binary.extend_from_slice(&(tet.len() as u32).to_le_bytes());
    for t in &tet {
        ascii.push_str("facet normal 0 0 0\nouter loop\n");
        binary.extend_from_slice(&[0; 12]);
        for p in t {
            ascii.push_str(&format!("vertex {} {} {}\n", p[0], p[1], p[2]));
            for c in p {
                binary.extend_from_slice(&c.to_le_bytes());
            }
        }
        ascii.push_str("endloop\nendfacet\n");
        binary.extend_from_slice(&[0, 0]);
    }
    ascii.push_str("endsolid tet\n");
    let settings = MeshSettings::default();
    for (name, bytes, obj) in [
        ("cube.obj", cube_obj.as_bytes(), true),
        ("tetrahedron.obj", tet_obj.as_bytes(), true),
        ("tetrahedron_ascii.stl", ascii.as_bytes(), false),
        ("tetrahedron_binary.stl", &binary[..], false),
    ] {
        let mesh = if obj {
            MeshObject::from_obj(bytes, &settings)
        } else {
            MeshObject::from_stl(bytes, &settings)
        };
        let mesh = mesh.unwrap_or_else(|e| panic!("mesh {name}: {e}"));
        assert!(mesh.is_closed(), "mesh {name} is closed");
        seeds.write("mesh_obj", name, bytes);
    }

    // The link-mesh loaders (mesh-loader; issue 35): the same OBJ and STL
    // files, and a Collada tetrahedron with a unit.
    let dae = r##"<?xml version="1.0"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit meter="0.01"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries><geometry id="g"><mesh>
    <source id="p"><float_array id="pa" count="12">0 0 0 1 0 0 0 1 0 0 0 1</float_array>
      <technique_common><accessor source="#pa" count="4" stride="3">
        <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
      </accessor></technique_common></source>
    <vertices id="v"><input semantic="POSITION" source="#p"/></vertices>
    <triangles count="4"><input semantic="VERTEX" source="#v" offset="0"/><p>0 2 1 0 1 3 0 3 2 1 2 3</p></triangles>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="s"><node id="n"><instance_geometry url="#g"/></node></visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>
"##;
    use prefgrasp::geometry::urdf_mesh::{MeshFormat, parse_mesh};
    for (target, name, bytes, format) in [
        (
            "link_mesh_obj",
            "cube.obj",
            cube_obj.as_bytes(),
            MeshFormat::Obj,
        ),
        (
            "link_mesh_obj",
            "tetrahedron.obj",
            tet_obj.as_bytes(),
            MeshFormat::Obj,
        ),
        (
            "link_mesh_stl",
            "tetrahedron_ascii.stl",
            ascii.as_bytes(),
            MeshFormat::Stl,
        ),
        (
            "link_mesh_stl",
            "tetrahedron_binary.stl",
            &binary[..],
            MeshFormat::Stl,
        ),
        (
            "link_mesh_dae",
            "tetrahedron.dae",
            dae.as_bytes(),
            MeshFormat::Collada,
        ),
    ] {
        let mesh = parse_mesh(bytes, format).unwrap_or_else(|e| panic!("mesh {name}: {e}"));
        assert!(mesh.closed_volume().is_some(), "mesh {name} is closed");
        seeds.write(target, name, bytes);
    }

    // Every target has seeds.
    for target in [
        "urdf_model",
        "hand_description",
        "hand",
        "trial_csv",
        "trial_json",
        "preference_model",
        "assistant_model",
        "gaussian_model",
        "study_config",
        "mesh_obj",
        "link_mesh_obj",
        "link_mesh_stl",
        "link_mesh_dae",
        "grasp_samples",
    ] {
        let n = std::fs::read_dir(seeds.dir.join(target))
            .map(|d| d.count())
            .unwrap_or(0);
        assert!(n > 0, "no seeds for {target}");
    }
    assert!(seeds.written >= 25, "{} seeds", seeds.written);
}
