//! `--policy python:PATH.py:ClassName` (or `python:module.path:ClassName`): a Python class loaded into the
//! embedded interpreter. The class has `reset(task, instruction)` and `act(obs) -> action`; its
//! constructor gets the `--policy-arg key=value` pairs as keyword arguments.
//!
//! The embedding binary initialises the interpreter first (numpy must be importable: the harness puts its
//! provisioned packages on sys.path; the user's own packages come from PYTHONPATH or `--python-path`).
//! Observation arrays cross as one buffer each (`np.frombuffer` over the bytes, no per-element work).
//! A call cannot be pre-empted in-process, so the timeout is checked when `act` returns.

use crate::wire::{action_from_array, action_from_fields, encode_observation, Field};
use contract::*;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList, PyModule};
use std::ffi::CString;
use std::time::{Duration, Instant};

const GLUE: &str = r#"
import importlib, importlib.util, os, sys, traceback
import numpy as np

def load(target, cls, kwargs):
    if target.endswith(".py"):
        path = os.path.abspath(target)
        name = "harness_user_policy_" + str(abs(hash(path)))
        mod = sys.modules.get(name)
        if mod is None:
            spec = importlib.util.spec_from_file_location(name, path)
            if spec is None:
                raise FileNotFoundError(path)
            mod = importlib.util.module_from_spec(spec)
            sys.modules[name] = mod
            spec.loader.exec_module(mod)
    else:
        mod = importlib.import_module(target)
    if not hasattr(mod, cls):
        raise AttributeError(f"{target} has no class {cls}")
    return getattr(mod, cls)(**kwargs)

def obs_dict(fields):
    out = {}
    for key, kind, a, dtype, shape in fields:
        out[key] = np.frombuffer(a, dtype=np.dtype(dtype)).reshape(shape) if kind == "array" else a
    return out

def parse(r):
    """('array', shape, values) or ('fields', {name: (shape, values)})."""
    if isinstance(r, dict):
        for k in ("actions", "action"):
            if k in r:
                return parse(r[k])
        return ("fields", {k: (list(np.shape(v)), np.asarray(v, dtype=np.float64).ravel().tolist()) for k, v in r.items()})
    a = np.asarray(r, dtype=np.float64)
    return ("array", list(a.shape), a.ravel().tolist())

def describe(e, tb=None):
    tb = traceback.extract_tb(tb or e.__traceback__)
    where = f" at {os.path.basename(tb[-1].filename)}:{tb[-1].lineno}" if tb else ""
    return f"{type(e).__name__}: {e}{where}"
"#;

pub struct PythonPolicy {
    spec: String,
    obj: Py<PyAny>,
    glue: Py<PyModule>,
    timeout: Duration,
}

fn glue(py: Python<'_>) -> PyResult<Bound<'_, PyModule>> {
    PyModule::from_code(
        py,
        &CString::new(GLUE).unwrap(),
        c"harness_policy_glue.py",
        c"harness_policy_glue",
    )
}

/// Guesses a Python value for `--policy-arg key=value`: int, float, bool, else the string.
fn arg_value<'py>(py: Python<'py>, v: &str) -> Bound<'py, PyAny> {
    if let Ok(i) = v.parse::<i64>() {
        return i.into_pyobject(py).unwrap().into_any();
    }
    // Only numerals become floats: Rust would also read "nan" or "inf" as numbers.
    if let (Ok(f), true) = (v.parse::<f64>(), v.bytes().any(|b| b.is_ascii_digit())) {
        return f.into_pyobject(py).unwrap().into_any();
    }
    match v {
        "true" | "True" => true.into_pyobject(py).unwrap().to_owned().into_any(),
        "false" | "False" => false.into_pyobject(py).unwrap().to_owned().into_any(),
        _ => v.into_pyobject(py).unwrap().into_any(),
    }
}

fn describe(py: Python<'_>, glue: &Bound<'_, PyModule>, e: &PyErr) -> String {
    glue.getattr("describe")
        .and_then(|d| d.call1((e.value(py), e.traceback(py))))
        .and_then(|s| s.extract::<String>())
        .unwrap_or_else(|_| e.to_string())
}

impl PythonPolicy {
    /// `spec` is what follows `python:`: `PATH.py:ClassName` or `module.path:ClassName`.
    pub fn load(spec: &str, args: &[(String, String)], timeout: Duration) -> Result<PythonPolicy, String> {
        let (target, class) = spec
            .rsplit_once(':')
            .filter(|(t, c)| !t.is_empty() && !c.is_empty())
            .ok_or_else(|| {
                format!("`python:{spec}`: expected python:PATH.py:ClassName or python:module.path:ClassName")
            })?;
        if target.ends_with(".py") && !std::path::Path::new(target).is_file() {
            return Err(format!("python policy file {target} does not exist"));
        }
        Python::attach(|py| {
            let g = glue(py).map_err(|e| e.to_string())?;
            let kwargs = PyDict::new(py);
            for (k, v) in args {
                kwargs.set_item(k, arg_value(py, v)).map_err(|e| e.to_string())?;
            }
            let obj = g
                .getattr("load")
                .and_then(|f| f.call1((target, class, kwargs)))
                .map_err(|e| format!("cannot load python policy {spec}: {}", describe(py, &g, &e)))?;
            for m in ["reset", "act"] {
                if !obj.hasattr(m).unwrap_or(false) {
                    return Err(format!("python policy {spec} has no method `{m}` (it needs reset(task, instruction) and act(obs))"));
                }
            }
            Ok(PythonPolicy {
                spec: spec.into(),
                obj: obj.unbind(),
                glue: g.unbind(),
                timeout,
            })
        })
    }

    fn call_act(&self, py: Python<'_>, obs: &Observation) -> Result<Action, PolicyError> {
        let g = self.glue.bind(py);
        let py_err = |e: PyErr| PolicyError::Failed(format!("python policy raised {}", describe(py, g, &e)));
        let fields = PyList::empty(py);
        for (key, f) in encode_observation(obs) {
            let item = match f {
                Field::Array(a) => (
                    key,
                    "array",
                    PyBytes::new(py, &a.data).into_any(),
                    a.dtype.numpy(),
                    a.shape,
                )
                    .into_pyobject(py),
                Field::Str(s) => (
                    key,
                    "value",
                    s.into_pyobject(py).unwrap().into_any(),
                    "",
                    Vec::<usize>::new(),
                )
                    .into_pyobject(py),
                Field::Int(i) => (
                    key,
                    "value",
                    i.into_pyobject(py).unwrap().into_any(),
                    "",
                    Vec::<usize>::new(),
                )
                    .into_pyobject(py),
                Field::StrList(v) => (
                    key,
                    "value",
                    v.into_pyobject(py).unwrap().into_any(),
                    "",
                    Vec::<usize>::new(),
                )
                    .into_pyobject(py),
            };
            fields.append(item.map_err(py_err)?).map_err(py_err)?;
        }
        let obs_dict = g
            .getattr("obs_dict")
            .and_then(|f| f.call1((fields,)))
            .map_err(py_err)?;
        let t0 = Instant::now();
        let r = self
            .obj
            .bind(py)
            .call_method1("act", (obs_dict,))
            .map_err(py_err)?;
        let took = t0.elapsed();
        if took > self.timeout {
            return Err(PolicyError::Failed(format!(
                "policy timeout: act took {:.1} s, over the --policy-timeout of {:.1} s",
                took.as_secs_f64(),
                self.timeout.as_secs_f64()
            )));
        }
        let parsed = g
            .getattr("parse")
            .and_then(|f| f.call1((r,)))
            .map_err(|e| PolicyError::Failed(format!("invalid action: {}", describe(py, g, &e))))?;
        let kind: String = parsed.get_item(0).and_then(|k| k.extract()).map_err(py_err)?;
        if kind == "array" {
            let shape: Vec<usize> = parsed.get_item(1).and_then(|v| v.extract()).map_err(py_err)?;
            let values: Vec<f64> = parsed.get_item(2).and_then(|v| v.extract()).map_err(py_err)?;
            action_from_array(&shape, &values)
        } else {
            let map: std::collections::HashMap<String, (Vec<usize>, Vec<f64>)> =
                parsed.get_item(1).and_then(|v| v.extract()).map_err(py_err)?;
            action_from_fields(&|k| map.get(k).cloned())
        }
    }
}

impl Policy for PythonPolicy {
    fn name(&self) -> String {
        format!("python:{}", self.spec)
    }
    fn needs(&self) -> ObservationNeeds {
        ObservationNeeds {
            cameras: true,
            expert: false,
            segmentation: false,
        }
    }
    fn reset(&mut self, ep: &EpisodeInfo) -> Result<(), PolicyError> {
        Python::attach(|py| {
            let g = self.glue.bind(py);
            self.obj
                .bind(py)
                .call_method1("reset", (ep.task.as_str(), ep.instruction.as_str()))
                .map(|_| ())
                .map_err(|e| {
                    PolicyError::Failed(format!("python policy reset raised {}", describe(py, g, &e)))
                })
        })
    }
    fn act(&mut self, obs: &Observation) -> Result<Action, PolicyError> {
        Python::attach(|py| self.call_act(py, obs))
    }
    fn metadata(&self) -> Option<String> {
        Some(serde_json::json!({ "adapter": "python", "spec": self.spec }).to_string())
    }
}
