//! Adapters for external learned policies: a Python class in the embedded interpreter, or a policy server
//! speaking openpi's websocket protocol. Both share the observation/action contract in `wire`.
pub mod python;
pub mod websocket;
pub mod wire;

use contract::Policy;
use policy::make_builtin;
use std::time::Duration;

/// What `--policy` and its options say.
#[derive(Clone, Debug, PartialEq)]
pub struct PolicySpec {
    /// `oracle`, `noop`, `python:PATH.py:Class`, `python:module:Class`, or `ws://HOST:PORT`.
    pub spec: String,
    /// `--policy-arg key=value` pairs (constructor keyword arguments of a Python policy).
    pub args: Vec<(String, String)>,
    /// Per-request timeout of external policies.
    pub timeout: Duration,
}

/// Builds a policy; errors name the valid forms.
pub fn make(p: &PolicySpec) -> Result<Box<dyn Policy>, String> {
    if let Some(rest) = p.spec.strip_prefix("python:") {
        return Ok(Box::new(python::PythonPolicy::load(rest, &p.args, p.timeout)?));
    }
    if p.spec.starts_with("ws://") || p.spec.starts_with("wss://") {
        return Ok(Box::new(websocket::WebsocketPolicy::connect(&p.spec, p.timeout)?));
    }
    if !p.args.is_empty() {
        return Err(format!("--policy-arg is only for python: policies, not `{}`", p.spec));
    }
    make_builtin(&p.spec).ok_or_else(|| {
        format!(
            "unknown policy `{}`; valid policies: {}, python:PATH.py:ClassName, python:module.path:ClassName, ws://HOST:PORT",
            p.spec,
            policy::BUILTIN_POLICIES.join(", ")
        )
    })
}
