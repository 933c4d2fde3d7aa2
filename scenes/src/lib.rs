//! MJCF scenes of the PerAct2 tasks (in `mjcf/`) and the bridge to MuJoCo: the official `mujoco` Python
//! package, embedded through pyo3 and provisioned by the harness itself.
pub mod bare;
pub mod python_env;
pub mod sim;
mod writer;

pub use sim::{
    add_feature_packages, extend_sys_path, init_python, mujoco_version, python_version, Contact, ModelInfo,
    ObjKind, RenderSettings, RenderWhat, Sim, SimState, SiteKinematics, GEOM_BOX, GEOM_CAPSULE,
    GEOM_CYLINDER, GEOM_ELLIPSOID, GEOM_MESH, GEOM_PLANE, GEOM_SPHERE,
};
pub use writer::SceneWriter;

use std::path::PathBuf;

/// Environment variable pointing at another directory of MJCF files (default: this crate's `mjcf/`).
pub const SCENES_DIR_ENV: &str = "HARNESS_SCENES_DIR";

/// Path of a scene file by name, e.g. `scene_path("lift_ball.xml")`.
pub fn scene_path(file: &str) -> PathBuf {
    let dir = std::env::var_os(SCENES_DIR_ENV)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("mjcf"));
    dir.join(file)
}
