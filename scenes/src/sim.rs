//! `Sim`: one MuJoCo model with its MjData (and an offscreen renderer), owned by one worker thread.
//!
//! Every method is one chunky crossing into Python (see bridge.py); arrays move through the buffer protocol.
//! mujoco releases the GIL inside mj_step, so several `Sim`s on several threads step in parallel; rendering
//! takes a process-wide lock (see `Sim::render`), so renders of different `Sim`s run one at a time.

use crate::python_env;
use anyhow::{anyhow, bail, Context, Result};
use contract::CameraObservation;
use nalgebra::UnitQuaternion;
use nalgebra::{Matrix3, Vector3};
use pyo3::buffer::PyBuffer;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyModule};
use std::collections::HashMap;
use std::path::Path;
use std::sync::OnceLock;

static BRIDGE_SRC: &str = include_str!("bridge.py");

/// Kinds of named MuJoCo objects the harness looks up.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ObjKind {
    Body,
    Joint,
    Geom,
    Site,
    Actuator,
    Camera,
    Material,
    Equality,
}

impl ObjKind {
    fn mj_name(self) -> &'static str {
        match self {
            ObjKind::Body => "mjOBJ_BODY",
            ObjKind::Joint => "mjOBJ_JOINT",
            ObjKind::Geom => "mjOBJ_GEOM",
            ObjKind::Site => "mjOBJ_SITE",
            ObjKind::Actuator => "mjOBJ_ACTUATOR",
            ObjKind::Camera => "mjOBJ_CAMERA",
            ObjKind::Material => "mjOBJ_MATERIAL",
            ObjKind::Equality => "mjOBJ_EQUALITY",
        }
    }
    const ALL: [ObjKind; 8] = [
        ObjKind::Body,
        ObjKind::Joint,
        ObjKind::Geom,
        ObjKind::Site,
        ObjKind::Actuator,
        ObjKind::Camera,
        ObjKind::Material,
        ObjKind::Equality,
    ];
}

/// Static model tables, read once at load.
#[derive(Clone, Debug)]
pub struct ModelInfo {
    pub nq: usize,
    pub nv: usize,
    pub nu: usize,
    pub nbody: usize,
    pub ngeom: usize,
    pub nsite: usize,
    pub ncam: usize,
    pub neq: usize,
    pub timestep: f64,
    pub jnt_qposadr: Vec<usize>,
    pub jnt_dofadr: Vec<usize>,
    pub jnt_type: Vec<i64>,
    pub jnt_range: Vec<[f64; 2]>,
    pub geom_bodyid: Vec<usize>,
    /// Material of each geom, None when it has none (the depth-corruption stage reads material names).
    pub geom_matid: Vec<Option<usize>>,
    /// MuJoCo's per-type size parameters of each geom (box: half extents; sphere: radius; capsule and
    /// cylinder: radius, half length), so tasks read object sizes from the MJCF instead of restating them.
    pub geom_size: Vec<[f64; 3]>,
    /// MuJoCo's `mjtGeom` of each geom (`GEOM_SPHERE`, `GEOM_CAPSULE`, `GEOM_CYLINDER`, `GEOM_BOX`, ...) and
    /// its pose in its body's frame (position; quaternion w,x,y,z): the shapes a camera policy may know
    /// as CAD models (`policy::perception` fits them to point clouds).
    pub geom_type: Vec<i64>,
    pub geom_pos: Vec<[f64; 3]>,
    pub geom_quat: Vec<[f64; 4]>,
    pub jnt_bodyid: Vec<usize>,
    pub body_parentid: Vec<usize>,
    /// Each body's frame in its parent's at the model's reference configuration (position; quaternion
    /// w,x,y,z), each joint's anchor and axis in its body's frame and the reference joint positions
    /// (`qpos0`, a hinge's `ref`), each site's frame in its body's: the static kinematics a camera policy may
    /// know from the MJCF (`policy::perception::joints` places an articulated part from its estimated joint value).
    pub body_pos: Vec<[f64; 3]>,
    pub body_quat: Vec<[f64; 4]>,
    pub jnt_pos: Vec<[f64; 3]>,
    pub jnt_axis: Vec<[f64; 3]>,
    pub qpos0: Vec<f64>,
    pub site_bodyid: Vec<usize>,
    pub site_pos: Vec<[f64; 3]>,
    pub site_quat: Vec<[f64; 4]>,
    pub actuator_ctrlrange: Vec<[f64; 2]>,
    /// Joint (or tendon) each actuator drives.
    pub actuator_trnid: Vec<usize>,
    pub cam_fovy_deg: Vec<f64>,
    names: HashMap<ObjKind, Vec<String>>,
}

impl ModelInfo {
    /// Id of a named object, with an error that names what exists when it does not.
    pub fn id(&self, kind: ObjKind, name: &str) -> Result<usize> {
        let names = &self.names[&kind];
        names.iter().position(|n| n == name).ok_or_else(|| {
            anyhow!(
                "the scene has no {kind:?} named `{name}` (it has: {})",
                names
                    .iter()
                    .filter(|n| !n.is_empty())
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
    }
    pub fn name(&self, kind: ObjKind, id: usize) -> &str {
        &self.names[&kind][id]
    }
    pub fn names(&self, kind: ObjKind) -> &[String] {
        &self.names[&kind]
    }
    /// The size parameters of a named geom (see `geom_size`).
    pub fn geom_size_of(&self, geom: &str) -> Result<[f64; 3]> {
        Ok(self.geom_size[self.id(ObjKind::Geom, geom)?])
    }
    /// Whether `body` is `ancestor` or lies below it in the kinematic tree.
    pub fn body_is_under(&self, mut body: usize, ancestor: usize) -> bool {
        loop {
            if body == ancestor {
                return true;
            }
            if body == 0 {
                return false;
            }
            body = self.body_parentid[body];
        }
    }
}

/// MuJoCo's `mjtGeom` values of the primitive shapes (`ModelInfo::geom_type`).
pub const GEOM_PLANE: i64 = 0;
pub const GEOM_SPHERE: i64 = 2;
pub const GEOM_CAPSULE: i64 = 3;
pub const GEOM_ELLIPSOID: i64 = 4;
pub const GEOM_CYLINDER: i64 = 5;
pub const GEOM_BOX: i64 = 6;
pub const GEOM_MESH: i64 = 7;

// The settings are plain data (a run's config.json holds them): `types` has them, below the simulator.
pub use types::RenderSettings;

/// Which images a render call produces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RenderWhat {
    pub rgb: bool,
    pub depth: bool,
    pub segmentation: bool,
}

/// Forward kinematics and Jacobians of one site at a joint vector (see `Sim::site_kinematics`).
#[derive(Clone, Debug)]
pub struct SiteKinematics {
    pub pos: Vector3<f64>,
    pub rot: Matrix3<f64>,
    /// 3×nv translational and rotational Jacobians, row-major.
    pub jacp: Vec<f64>,
    pub jacr: Vec<f64>,
}

/// A contact between two geoms; `dist` < 0 means penetration.
#[derive(Clone, Copy, Debug)]
pub struct Contact {
    pub geom1: usize,
    pub geom2: usize,
    pub dist: f64,
}

/// What success conditions and experts read: positions and orientations of everything, joint positions and
/// contacts, copied out of MjData in one go.
#[derive(Clone, Debug, Default)]
pub struct SimState {
    pub time: f64,
    pub qpos: Vec<f64>,
    pub qvel: Vec<f64>,
    pub xpos: Vec<[f64; 3]>,
    /// Body orientations, quaternion w,x,y,z (MuJoCo order).
    pub xquat: Vec<[f64; 4]>,
    pub site_xpos: Vec<[f64; 3]>,
    pub site_xmat: Vec<[f64; 9]>,
    pub contacts: Vec<Contact>,
    /// Signed distance of each watched geom pair (`Sim::watch_pairs`), capped at 1 cm; ≤ 0 = touching or
    /// overlapping.
    pub pair_distances: Vec<((usize, usize), f64)>,
    /// Which equality constraints are on (the rlbench grasp mode's welds among them).
    pub eq_active: Vec<bool>,
}

impl SimState {
    /// The watched distance between two geoms (in either order), None when the pair is not watched.
    pub fn distance(&self, a: usize, b: usize) -> Option<f64> {
        self.pair_distances
            .iter()
            .find(|((x, y), _)| (*x == a && *y == b) || (*x == b && *y == a))
            .map(|(_, d)| *d)
    }
}

/// Process-wide handle to the bridge module; imported once.
fn bridge(py: Python<'_>) -> PyResult<Bound<'_, PyModule>> {
    static MODULE: OnceLock<Py<PyModule>> = OnceLock::new();
    if let Some(m) = MODULE.get() {
        return Ok(m.bind(py).clone());
    }
    let m = PyModule::from_code(
        py,
        &std::ffi::CString::new(BRIDGE_SRC).unwrap(),
        c"bridge.py",
        c"harness_bridge",
    )?;
    let _ = MODULE.set(m.clone().unbind());
    Ok(m)
}

/// Initialises the embedded interpreter once: EGL for headless rendering, provisioned packages on sys.path.
pub fn init_python() -> Result<()> {
    static INIT: OnceLock<Result<(), String>> = OnceLock::new();
    INIT.get_or_init(|| {
        let dir = python_env::packages_dir().map_err(|e| format!("{e:#}"))?;
        // Must be set before mujoco is first imported; a user's explicit choice wins.
        if std::env::var_os("MUJOCO_GL").is_none() {
            std::env::set_var("MUJOCO_GL", "egl");
        }
        if std::env::var_os("PYOPENGL_PLATFORM").is_none() {
            std::env::set_var("PYOPENGL_PLATFORM", std::env::var("MUJOCO_GL").unwrap_or_default());
        }
        Python::attach(|py| -> PyResult<()> {
            let sys = py.import("sys")?;
            sys.getattr("path")?.call_method1("insert", (0, dir.to_string_lossy().to_string()))?;
            py.import("mujoco")?;
            bridge(py)?;
            Ok(())
        })
        .map_err(|e| {
            let msg = e.to_string();
            if msg.contains("EGL") || msg.contains("libEGL") || msg.contains("OpenGL") {
                format!("cannot initialise headless rendering ({msg}); install EGL and Mesa (Debian: apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri libgles2)")
            } else {
                format!("cannot import mujoco from {} ({msg}); delete that directory to reprovision it", dir.display())
            }
        })
    })
    .clone()
    .map_err(|e| anyhow!(e))
}

/// Appends directories to the embedded interpreter's sys.path (a user's own packages, after the pinned
/// ones so that the harness's numpy and mujoco win).
pub fn extend_sys_path(dirs: &[std::path::PathBuf]) -> Result<()> {
    init_python()?;
    Python::attach(|py| -> PyResult<()> {
        let path = py.import("sys")?.getattr("path")?;
        for d in dirs {
            path.call_method1("append", (d.to_string_lossy().to_string(),))?;
        }
        Ok(())
    })
    .map_err(py_err)
}

/// Provisions the packages of an optional feature (`python_env::feature_packages_dir`) and appends their
/// directory to the embedded interpreter's sys.path (once per process).
pub fn add_feature_packages(label: &str, pins: &[&str]) -> Result<std::path::PathBuf> {
    init_python()?;
    let dir = python_env::feature_packages_dir(label, pins)?;
    let d = dir.to_string_lossy().to_string();
    Python::attach(|py| -> PyResult<()> {
        let path = py.import("sys")?.getattr("path")?;
        if !path.contains(&d)? {
            path.call_method1("append", (d,))?;
        }
        Ok(())
    })
    .map_err(py_err)?;
    Ok(dir)
}

/// Version of the mujoco package actually loaded.
pub fn mujoco_version() -> Result<String> {
    init_python()?;
    Python::attach(|py| -> PyResult<String> { bridge(py)?.getattr("version")?.call0()?.extract() })
        .map_err(py_err)
}

/// The embedded interpreter's version, e.g. `3.12.3` (with its suffix, e.g. `3.13.0rc1`, on a pre-release).
pub fn python_version() -> Result<String> {
    init_python()?;
    Ok(Python::attach(|py| {
        let v = py.version_info();
        format!("{}.{}.{}{}", v.major, v.minor, v.patch, v.suffix.unwrap_or(""))
    }))
}

pub(crate) fn py_err(e: PyErr) -> anyhow::Error {
    Python::attach(|py| {
        let tb = e.traceback(py).and_then(|t| t.format().ok()).unwrap_or_default();
        anyhow!("python: {e}\n{tb}")
    })
}

pub struct Sim {
    pub(crate) obj: Py<PyAny>,
    pub model: ModelInfo,
    render: Option<RenderSettings>,
    /// The pairs `state` reports distances of (see `watch_pairs`).
    watched: Vec<(usize, usize)>,
    // Views of MjData arrays (numpy arrays alias MuJoCo's memory for the life of the MjData).
    qpos: Py<PyAny>,
    qvel: Py<PyAny>,
    ctrl: Py<PyAny>,
    ik_qpos: Py<PyAny>,
    xpos: Py<PyAny>,
    xquat: Py<PyAny>,
    site_xpos: Py<PyAny>,
    site_xmat: Py<PyAny>,
    cam_xpos: Py<PyAny>,
    cam_xmat: Py<PyAny>,
}

fn read_f64(py: Python<'_>, obj: &Py<PyAny>) -> PyResult<Vec<f64>> {
    PyBuffer::<f64>::get(obj.bind(py))?.to_vec(py)
}

/// The `i`th of equally sized views in a stacked buffer (empty when that image was not rendered).
fn view_slice<T: Clone>(buf: &[T], i: usize, n: usize) -> Vec<T> {
    if buf.is_empty() {
        Vec::new()
    } else {
        buf[i * n..(i + 1) * n].to_vec()
    }
}

fn chunk<const N: usize>(v: &[f64]) -> Vec<[f64; N]> {
    v.chunks_exact(N).map(|c| c.try_into().unwrap()).collect()
}

impl Sim {
    /// Loads an MJCF file. `render` None means this Sim never renders (no GL context is created).
    pub fn load(xml: &Path, render: Option<RenderSettings>) -> Result<Sim> {
        Self::load_with_graspables(xml, render, &[])
    }

    /// Loads an MJCF file with, for each arm and each named graspable body, an inactive weld
    /// `<arm>_grasp_<body>` from the hand to the body (the rlbench grasp mode switches them).
    pub fn load_with_graspables(
        xml: &Path,
        render: Option<RenderSettings>,
        graspables: &[&str],
    ) -> Result<Sim> {
        init_python()?;
        if !xml.is_file() {
            bail!("scene file {} does not exist", xml.display());
        }
        Python::attach(|py| -> PyResult<Sim> {
            let b = bridge(py)?;
            let obj = b
                .getattr("Sim")?
                .call1((xml.to_string_lossy().to_string(), graspables.to_vec()))?;
            let arrays = obj.call_method0("model_arrays")?;
            let arrays = arrays.cast::<PyDict>()?;
            let get_i = |k: &str| -> PyResult<Vec<usize>> {
                Ok(PyBuffer::<i64>::get(&arrays.get_item(k)?.unwrap())?
                    .to_vec(py)?
                    .into_iter()
                    .map(|x| x as usize)
                    .collect())
            };
            let get_f = |k: &str| -> PyResult<Vec<f64>> {
                PyBuffer::<f64>::get(&arrays.get_item(k)?.unwrap())?.to_vec(py)
            };
            let dims = get_i("dims")?;
            let mut names = HashMap::new();
            for kind in ObjKind::ALL {
                let v: Vec<String> = obj.call_method1("names", (kind.mj_name(),))?.extract()?;
                names.insert(kind, v);
            }
            let model = ModelInfo {
                nq: dims[0],
                nv: dims[1],
                nu: dims[2],
                nbody: dims[3],
                ngeom: dims[4],
                nsite: dims[5],
                ncam: dims[6],
                neq: dims[7],
                timestep: get_f("timestep")?[0],
                jnt_qposadr: get_i("jnt_qposadr")?,
                jnt_dofadr: get_i("jnt_dofadr")?,
                jnt_type: PyBuffer::<i64>::get(&arrays.get_item("jnt_type")?.unwrap())?.to_vec(py)?,
                jnt_range: chunk::<2>(&get_f("jnt_range")?),
                geom_bodyid: get_i("geom_bodyid")?,
                geom_matid: PyBuffer::<i64>::get(&arrays.get_item("geom_matid")?.unwrap())?
                    .to_vec(py)?
                    .into_iter()
                    .map(|m| usize::try_from(m).ok())
                    .collect(),
                geom_size: chunk::<3>(&get_f("geom_size")?),
                geom_type: PyBuffer::<i64>::get(&arrays.get_item("geom_type")?.unwrap())?.to_vec(py)?,
                geom_pos: chunk::<3>(&get_f("geom_pos")?),
                geom_quat: chunk::<4>(&get_f("geom_quat")?),
                jnt_bodyid: get_i("jnt_bodyid")?,
                body_parentid: get_i("body_parentid")?,
                body_pos: chunk::<3>(&get_f("body_pos")?),
                body_quat: chunk::<4>(&get_f("body_quat")?),
                jnt_pos: chunk::<3>(&get_f("jnt_pos")?),
                jnt_axis: chunk::<3>(&get_f("jnt_axis")?),
                qpos0: get_f("qpos0")?,
                site_bodyid: get_i("site_bodyid")?,
                site_pos: chunk::<3>(&get_f("site_pos")?),
                site_quat: chunk::<4>(&get_f("site_quat")?),
                actuator_ctrlrange: chunk::<2>(&get_f("actuator_ctrlrange")?),
                actuator_trnid: get_i("actuator_trnid")?,
                cam_fovy_deg: get_f("cam_fovy")?,
                names,
            };
            let d = obj.getattr("d")?;
            let ik = obj.getattr("ik")?;
            let field = |o: &Bound<'_, PyAny>, n: &str| -> PyResult<Py<PyAny>> { Ok(o.getattr(n)?.unbind()) };
            if let Some(r) = &render {
                obj.call_method1(
                    "setup_render",
                    (r.width, r.height, r.shadows, r.reflections, r.multisample),
                )?;
            }
            Ok(Sim {
                model,
                render: render.clone(),
                watched: Vec::new(),
                qpos: field(&d, "qpos")?,
                qvel: field(&d, "qvel")?,
                ctrl: field(&d, "ctrl")?,
                ik_qpos: field(&ik, "qpos")?,
                xpos: field(&d, "xpos")?,
                xquat: field(&d, "xquat")?,
                site_xpos: field(&d, "site_xpos")?,
                site_xmat: field(&d, "site_xmat")?,
                cam_xpos: field(&d, "cam_xpos")?,
                cam_xmat: field(&d, "cam_xmat")?,
                obj: obj.unbind(),
            })
        })
        .map_err(py_err)
        .with_context(|| format!("loading scene {}", xml.display()))
    }

    fn call0(&self, name: &str) -> Result<()> {
        Python::attach(|py| self.obj.bind(py).call_method0(name).map(|_| ())).map_err(py_err)
    }

    /// mj_resetData: the model's default state, zero time, cleared warm start.
    pub fn reset(&mut self) -> Result<()> {
        self.call0("reset")
    }

    /// mj_forward: recompute positions, contacts and sensors from qpos/qvel without advancing time.
    pub fn forward(&mut self) -> Result<()> {
        self.call0("forward")
    }

    /// `n` physics steps in one call (mj_step with nstep; the GIL is released inside).
    pub fn step(&mut self, n: usize) -> Result<()> {
        Python::attach(|py| self.obj.bind(py).call_method1("step", (n,)).map(|_| ())).map_err(py_err)
    }

    pub fn qpos(&self) -> Result<Vec<f64>> {
        Python::attach(|py| read_f64(py, &self.qpos)).map_err(py_err)
    }
    pub fn qvel(&self) -> Result<Vec<f64>> {
        Python::attach(|py| read_f64(py, &self.qvel)).map_err(py_err)
    }
    pub fn ctrl(&self) -> Result<Vec<f64>> {
        Python::attach(|py| read_f64(py, &self.ctrl)).map_err(py_err)
    }
    pub fn set_qpos(&mut self, q: &[f64]) -> Result<()> {
        Python::attach(|py| PyBuffer::<f64>::get(self.qpos.bind(py))?.copy_from_slice(py, q)).map_err(py_err)
    }
    pub fn set_qvel(&mut self, v: &[f64]) -> Result<()> {
        Python::attach(|py| PyBuffer::<f64>::get(self.qvel.bind(py))?.copy_from_slice(py, v)).map_err(py_err)
    }
    pub fn set_ctrl(&mut self, u: &[f64]) -> Result<()> {
        Python::attach(|py| PyBuffer::<f64>::get(self.ctrl.bind(py))?.copy_from_slice(py, u)).map_err(py_err)
    }

    /// Writes `ctrl` and then steps `n` times: the control loop's one crossing per tick.
    pub fn set_ctrl_and_step(&mut self, u: &[f64], n: usize) -> Result<()> {
        Python::attach(|py| -> PyResult<()> {
            PyBuffer::<f64>::get(self.ctrl.bind(py))?.copy_from_slice(py, u)?;
            self.obj.bind(py).call_method1("step", (n,))?;
            Ok(())
        })
        .map_err(py_err)
    }

    /// Sets a geom's colour in the model (for colour variations; affects RGB, not segmentation).
    pub fn set_geom_rgba(&mut self, geom: usize, rgba: [f32; 4]) -> Result<()> {
        Python::attach(|py| {
            self.obj
                .bind(py)
                .call_method1("set_geom_rgba", (geom, rgba.to_vec()))
                .map(|_| ())
        })
        .map_err(py_err)
    }

    /// Writes a free joint's pose into qpos and zeroes its velocity. The one place where nalgebra's
    /// quaternion meets MuJoCo's w,x,y,z order.
    pub fn set_free_pose(&mut self, joint: usize, pos: [f64; 3], rot: &UnitQuaternion<f64>) -> Result<()> {
        let quat_wxyz = [rot.w, rot.i, rot.j, rot.k];
        let (qa, va) = (self.model.jnt_qposadr[joint], self.model.jnt_dofadr[joint]);
        let mut q = self.qpos()?;
        q[qa..qa + 3].copy_from_slice(&pos);
        q[qa + 3..qa + 7].copy_from_slice(&quat_wxyz);
        self.set_qpos(&q)?;
        let mut v = self.qvel()?;
        v[va..va + 6].fill(0.0);
        self.set_qvel(&v)
    }

    /// Copies positions, orientations, joint state and contacts out of MjData.
    /// Geom pairs whose distances every later `state` reports (RLBench's proximity sensors as overlap tests).
    pub fn watch_pairs(&mut self, pairs: &[(usize, usize)]) -> Result<()> {
        let flat: Vec<i64> = pairs.iter().flat_map(|&(a, b)| [a as i64, b as i64]).collect();
        Python::attach(|py| self.obj.bind(py).call_method1("watch_pairs", (flat,)).map(|_| ()))
            .map_err(py_err)?;
        self.watched = pairs.to_vec();
        Ok(())
    }

    /// Signed distance between two geoms now (capped at 1 cm), on demand.
    pub fn geom_distance(&self, a: usize, b: usize) -> Result<f64> {
        Python::attach(|py| self.obj.bind(py).call_method1("geom_distance", (a, b))?.extract())
            .map_err(py_err)
    }

    /// Switches equality constraint `eq` (a grasp weld) on, holding its second body where it is now
    /// relative to the first; `detach` switches it off.
    pub fn attach(&mut self, eq: usize) -> Result<()> {
        Python::attach(|py| self.obj.bind(py).call_method1("attach", (eq,)).map(|_| ())).map_err(py_err)
    }
    pub fn detach(&mut self, eq: usize) -> Result<()> {
        Python::attach(|py| self.obj.bind(py).call_method1("detach", (eq,)).map(|_| ())).map_err(py_err)
    }

    pub fn state(&self) -> Result<SimState> {
        Python::attach(|py| -> PyResult<SimState> {
            let obj = self.obj.bind(py);
            let contacts = obj.call_method0("contacts")?;
            let c = PyBuffer::<f64>::get(&contacts)?.to_vec(py)?;
            let pair_distances = if self.watched.is_empty() {
                Vec::new()
            } else {
                let d = PyBuffer::<f64>::get(&obj.call_method0("distances")?)?.to_vec(py)?;
                self.watched.iter().copied().zip(d).collect()
            };
            let eq_active = if self.model.neq == 0 {
                Vec::new()
            } else {
                PyBuffer::<u8>::get(&obj.call_method0("eq_active")?)?
                    .to_vec(py)?
                    .into_iter()
                    .map(|b| b != 0)
                    .collect()
            };
            let time: f64 = obj.getattr("d")?.getattr("time")?.extract()?;
            Ok(SimState {
                time,
                qpos: read_f64(py, &self.qpos)?,
                qvel: read_f64(py, &self.qvel)?,
                xpos: chunk::<3>(&read_f64(py, &self.xpos)?),
                xquat: chunk::<4>(&read_f64(py, &self.xquat)?),
                site_xpos: chunk::<3>(&read_f64(py, &self.site_xpos)?),
                site_xmat: chunk::<9>(&read_f64(py, &self.site_xmat)?),
                contacts: c
                    .chunks_exact(3)
                    .map(|r| Contact {
                        geom1: r[0] as usize,
                        geom2: r[1] as usize,
                        dist: r[2],
                    })
                    .collect(),
                pair_distances,
                eq_active,
            })
        })
        .map_err(py_err)
    }

    /// Every contact with its force as MuJoCo's mj_contactForce gives it: 6 components in the contact frame,
    /// the normal force (N, ≥ 0) first. For calibration tools (grip force); the control loop never reads it.
    pub fn contact_forces(&self) -> Result<Vec<(Contact, [f64; 6])>> {
        Python::attach(|py| -> PyResult<Vec<(Contact, [f64; 6])>> {
            let out = self.obj.bind(py).call_method0("contact_forces")?;
            let c = PyBuffer::<f64>::get(&out)?.to_vec(py)?;
            Ok(c.chunks_exact(9)
                .map(|r| {
                    (
                        Contact {
                            geom1: r[0] as usize,
                            geom2: r[1] as usize,
                            dist: r[2],
                        },
                        r[3..9].try_into().unwrap(),
                    )
                })
                .collect())
        })
        .map_err(py_err)
    }

    /// Forward kinematics of `sites` at joint vector `qpos`, on a scratch MjData (the episode is untouched).
    pub fn site_kinematics(&self, qpos: &[f64], sites: &[usize]) -> Result<Vec<SiteKinematics>> {
        let nv = self.model.nv;
        let stride = 12 + 6 * nv;
        let flat = Python::attach(|py| -> PyResult<Vec<f64>> {
            PyBuffer::<f64>::get(self.ik_qpos.bind(py))?.copy_from_slice(py, qpos)?;
            let out = self.obj.bind(py).call_method1("fk_sites", (sites.to_vec(),))?;
            PyBuffer::<f64>::get(&out)?.to_vec(py)
        })
        .map_err(py_err)?;
        Ok(flat
            .chunks_exact(stride)
            .map(|s| SiteKinematics {
                pos: Vector3::new(s[0], s[1], s[2]),
                rot: Matrix3::from_row_slice(&s[3..12]),
                jacp: s[12..12 + 3 * nv].to_vec(),
                jacr: s[12 + 3 * nv..].to_vec(),
            })
            .collect())
    }

    /// Renders the cameras at the current state; the point clouds are left empty (see
    /// `CameraObservation::compute_point_cloud`).
    pub fn render(&mut self, cameras: &[usize], what: RenderWhat) -> Result<Vec<CameraObservation>> {
        let settings = self
            .render
            .clone()
            .ok_or_else(|| anyhow!("this Sim was loaded without rendering"))?;
        // One render at a time per process. Each worker has its own GL context, but concurrent rendering
        // on two threads (mujoco releases the GIL inside mjr_render) made Mesa's software rasteriser
        // return a different image now and then under load: measured, 1 of 6 loaded runs of 8 camera
        // episodes diverged with 2 workers, none with 1. Taken before the GIL, so it cannot deadlock.
        let _one_at_a_time = RENDER_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        let (w, h, v) = (settings.width, settings.height, cameras.len());
        let (rgb, depth, seg, cam_pos, cam_mat) = Python::attach(|py| -> PyResult<_> {
            let np = py.import("numpy")?;
            let rgb = np.call_method1("zeros", ((v, h, w, 3), "uint8"))?;
            let depth = np.call_method1("zeros", ((v, h, w), "float32"))?;
            let seg = np.call_method1("zeros", ((v, h, w), "int32"))?;
            self.obj.bind(py).call_method1(
                "render",
                (
                    cameras.to_vec(),
                    what.rgb,
                    what.depth,
                    what.segmentation,
                    &rgb,
                    &depth,
                    &seg,
                ),
            )?;
            Ok((
                if what.rgb {
                    PyBuffer::<u8>::get(&rgb)?.to_vec(py)?
                } else {
                    Vec::new()
                },
                if what.depth {
                    PyBuffer::<f32>::get(&depth)?.to_vec(py)?
                } else {
                    Vec::new()
                },
                if what.segmentation {
                    PyBuffer::<i32>::get(&seg)?.to_vec(py)?
                } else {
                    Vec::new()
                },
                read_f64(py, &self.cam_xpos)?,
                read_f64(py, &self.cam_xmat)?,
            ))
        })
        .map_err(py_err)?;
        let px = w * h;
        Ok(cameras
            .iter()
            .enumerate()
            .map(|(i, &cid)| CameraObservation {
                name: self.model.name(ObjKind::Camera, cid).to_string(),
                width: w,
                height: h,
                rgb: view_slice(&rgb, i, px * 3),
                depth: view_slice(&depth, i, px),
                segmentation: view_slice(&seg, i, px),
                intrinsics: intrinsics(self.model.cam_fovy_deg[cid], w, h),
                extrinsics: extrinsics(&cam_pos[cid * 3..cid * 3 + 3], &cam_mat[cid * 9..cid * 9 + 9]),
                point_cloud: Vec::new(),
                masks: Vec::new(),
            })
            .collect())
    }
}

/// One render (or renderer teardown) at a time per process; see `Sim::render`.
static RENDER_LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

impl Drop for Sim {
    /// Frees the renderer on this thread, with its own GL context current (see bridge.py `close`), under
    /// the render lock like any other GL work.
    fn drop(&mut self) {
        if self.render.is_some() {
            let _one_at_a_time = RENDER_LOCK.lock().unwrap_or_else(|e| e.into_inner());
            let _ = Python::attach(|py| self.obj.bind(py).call_method0("close").map(|_| ()));
        }
    }
}

/// OpenCV pinhole intrinsics of a MuJoCo camera: `fovy` is vertical, pixels are square, and pixel (0,0)'s
/// centre is at coordinate (0,0), so the principal point sits at ((W-1)/2, (H-1)/2).
pub fn intrinsics(fovy_deg: f64, width: usize, height: usize) -> [[f64; 3]; 3] {
    let f = 0.5 * height as f64 / (0.5 * fovy_deg.to_radians()).tan();
    [
        [f, 0.0, (width as f64 - 1.0) / 2.0],
        [0.0, f, (height as f64 - 1.0) / 2.0],
        [0.0, 0.0, 1.0],
    ]
}

/// Camera-to-world transform in the OpenCV camera convention: MuJoCo cameras look along their −z with y up,
/// so the OpenCV axes are (x, −y, −z) of MuJoCo's camera frame.
pub fn extrinsics(pos: &[f64], xmat: &[f64]) -> [[f64; 4]; 4] {
    let r = Matrix3::from_row_slice(xmat);
    let flip = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
    let rc = r * flip;
    let mut t = [[0.0; 4]; 4];
    for i in 0..3 {
        for j in 0..3 {
            t[i][j] = rc[(i, j)];
        }
        t[i][3] = pos[i];
    }
    t[3][3] = 1.0;
    t
}
