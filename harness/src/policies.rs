//! The policy factory: a built-in policy (`policy::make_builtin`) or an external one (`adapters`: python:,
//! ws://). The choice is made here, above both, so the adapters do not link the built-in policies.

use anyhow::Result;
use contract::Policy;
use std::sync::Arc;

/// Makes a fresh policy instance for worker `w` (0-based; with several servers, w picks the first one).
pub type PolicyFactory = Arc<dyn Fn(usize) -> Result<Box<dyn contract::Policy>> + Send + Sync>;

pub use adapters::PolicySpec;

/// Builds a policy; errors name the valid forms.
pub fn make(p: &PolicySpec) -> Result<Box<dyn Policy>, String> {
    make_for_worker(p, 0)
}

/// Builds worker `worker`'s instance: an external policy (`adapters::make_external_for_worker`: over several
/// servers, it starts on server `worker mod S`), else a built-in one.
pub fn make_for_worker(p: &PolicySpec, worker: usize) -> Result<Box<dyn Policy>, String> {
    if let Some(external) = adapters::make_external_for_worker(p, worker)? {
        return Ok(external);
    }
    if !p.args.is_empty() {
        return Err(format!(
            "--policy-arg is only for python: policies, not `{}`",
            p.spec
        ));
    }
    policy::build_builtin(&p.spec).unwrap_or_else(|| {
        Err(format!("unknown policy `{}`; valid policies: {}, python:PATH.py:ClassName, python:module.path:ClassName, ws://HOST:PORT", p.spec, policy::builtin_forms()))
    })
}

/// Checks the policy by building it once (a python: class is loaded, every server is reached), then returns
/// a factory that builds one instance per worker.
pub fn policy_factory(spec: &PolicySpec) -> Result<PolicyFactory> {
    // A python: policy needs the interpreter, with the pinned packages on its path, before it loads.
    scenes::init_python()?;
    match adapters::servers(&spec.spec).map_err(anyhow::Error::msg)? {
        Some(urls) if urls.len() > 1 => {
            for url in urls {
                make(&PolicySpec {
                    spec: url,
                    ..spec.clone()
                })
                .map_err(anyhow::Error::msg)?;
            }
        }
        _ => drop(make(spec).map_err(anyhow::Error::msg)?),
    }
    let spec = spec.clone();
    Ok(Arc::new(move |w| {
        make_for_worker(&spec, w).map_err(anyhow::Error::msg)
    }))
}
