//! What a task may do to the scene when it sets up an episode: place free bodies, set joint positions,
//! recolour geoms, and read the model. Nothing else of `Sim` (stepping, rendering, control) is reachable
//! from a task's setup. The harness recomputes the derived state (mj_forward) once the task is done.

use crate::sim::{ModelInfo, Sim};
use anyhow::Result;
use nalgebra::{UnitQuaternion, Vector3};

pub struct SceneWriter<'a> {
    sim: &'a mut Sim,
}

impl<'a> SceneWriter<'a> {
    pub fn new(sim: &'a mut Sim) -> SceneWriter<'a> {
        SceneWriter { sim }
    }

    pub fn model(&self) -> &ModelInfo {
        &self.sim.model
    }

    /// Puts a free body (by its free joint) at a world pose, at rest.
    pub fn place_free(&mut self, joint: usize, pos: Vector3<f64>, rot: &UnitQuaternion<f64>) -> Result<()> {
        self.sim.set_free_pose(joint, pos.into(), rot)
    }

    /// Sets a hinge or slide joint's position, at rest.
    pub fn set_joint(&mut self, joint: usize, value: f64) -> Result<()> {
        let (qa, va) = (
            self.sim.model.jnt_qposadr[joint],
            self.sim.model.jnt_dofadr[joint],
        );
        let mut q = self.sim.qpos()?;
        q[qa] = value;
        self.sim.set_qpos(&q)?;
        let mut v = self.sim.qvel()?;
        v[va] = 0.0;
        self.sim.set_qvel(&v)
    }

    /// Sets ball joints' orientations (quaternions relative to their parent bodies), at rest: a chain of
    /// links (a rope) laid out in one go.
    pub fn set_ball_joints(&mut self, joints: &[(usize, UnitQuaternion<f64>)]) -> Result<()> {
        let mut q = self.sim.qpos()?;
        let mut v = self.sim.qvel()?;
        for (joint, rot) in joints {
            let (qa, va) = (
                self.sim.model.jnt_qposadr[*joint],
                self.sim.model.jnt_dofadr[*joint],
            );
            q[qa..qa + 4].copy_from_slice(&[rot.w, rot.i, rot.j, rot.k]);
            v[va..va + 3].fill(0.0);
        }
        self.sim.set_qpos(&q)?;
        self.sim.set_qvel(&v)
    }

    /// Sets a geom's colour (colour variations; changes RGB, not segmentation).
    pub fn set_geom_rgba(&mut self, geom: usize, rgba: [f32; 4]) -> Result<()> {
        self.sim.set_geom_rgba(geom, rgba)
    }
}
