# The Python half of the MuJoCo bridge, embedded into the harness binary (scenes/src/sim.rs).
#
# It exists so that every crossing from Rust into Python does a chunk of work: one call steps N physics steps,
# one call renders every requested view, one call evaluates forward kinematics and Jacobians of all tool sites.
# Arrays come back as preallocated numpy arrays that Rust reads through the buffer protocol. No control
# logic lives here: the control loop, IK and keypose logic are in Rust.
import numpy as np
import mujoco


def version():
    return mujoco.__version__


class Sim:
    def __init__(self, xml_path, graspables=()):
        if graspables:
            # RLBench's grasp mode: an inactive weld from each hand to each registered graspable body,
            # `<arm>_grasp_<body>`, switched on when that gripper closes with the body inside its attach
            # volume and off when it opens (scenes/robot/src/control.rs).
            spec = mujoco.MjSpec.from_file(xml_path)
            for arm in ("left", "right"):
                for body in graspables:
                    e = spec.add_equality()
                    e.type = mujoco.mjtEq.mjEQ_WELD
                    e.objtype = mujoco.mjtObj.mjOBJ_BODY
                    e.name = f"{arm}_grasp_{body}"
                    e.name1 = f"{arm}_hand"
                    e.name2 = body
                    e.active = False
            self.m = spec.compile()
        else:
            self.m = mujoco.MjModel.from_xml_path(xml_path)
        self.d = mujoco.MjData(self.m)
        self._pairs = np.zeros((0, 2), dtype=np.int64)
        self._fromto = np.zeros(6)
        # A second MjData for IK: forward kinematics at candidate joint vectors without touching the episode.
        self.ik = mujoco.MjData(self.m)
        self._gl = None
        self._fk_out = {}

    # ---- model tables, read once by Rust -------------------------------------------------------------------
    def names(self, objtype):
        t = getattr(mujoco.mjtObj, objtype)
        n = {
            "mjOBJ_BODY": self.m.nbody,
            "mjOBJ_JOINT": self.m.njnt,
            "mjOBJ_GEOM": self.m.ngeom,
            "mjOBJ_SITE": self.m.nsite,
            "mjOBJ_ACTUATOR": self.m.nu,
            "mjOBJ_CAMERA": self.m.ncam,
            "mjOBJ_MATERIAL": self.m.nmat,
            "mjOBJ_EQUALITY": self.m.neq,
        }[objtype]
        return [mujoco.mj_id2name(self.m, t, i) or "" for i in range(n)]

    def model_arrays(self):
        m = self.m
        return {
            "jnt_qposadr": np.asarray(m.jnt_qposadr, dtype=np.int64),
            "jnt_dofadr": np.asarray(m.jnt_dofadr, dtype=np.int64),
            "jnt_type": np.asarray(m.jnt_type, dtype=np.int64),
            "jnt_range": np.ascontiguousarray(m.jnt_range, dtype=np.float64).ravel(),
            "geom_bodyid": np.asarray(m.geom_bodyid, dtype=np.int64),
            "geom_matid": np.asarray(m.geom_matid, dtype=np.int64),
            "geom_size": np.ascontiguousarray(m.geom_size, dtype=np.float64).ravel(),
            "geom_type": np.asarray(m.geom_type, dtype=np.int64),
            "geom_pos": np.ascontiguousarray(m.geom_pos, dtype=np.float64).ravel(),
            "geom_quat": np.ascontiguousarray(m.geom_quat, dtype=np.float64).ravel(),
            "jnt_bodyid": np.asarray(m.jnt_bodyid, dtype=np.int64),
            "body_parentid": np.asarray(m.body_parentid, dtype=np.int64),
            "body_pos": np.ascontiguousarray(m.body_pos, dtype=np.float64).ravel(),
            "body_quat": np.ascontiguousarray(m.body_quat, dtype=np.float64).ravel(),
            "jnt_pos": np.ascontiguousarray(m.jnt_pos, dtype=np.float64).ravel(),
            "jnt_axis": np.ascontiguousarray(m.jnt_axis, dtype=np.float64).ravel(),
            "qpos0": np.ascontiguousarray(m.qpos0, dtype=np.float64).ravel(),
            "site_bodyid": np.asarray(m.site_bodyid, dtype=np.int64),
            "site_pos": np.ascontiguousarray(m.site_pos, dtype=np.float64).ravel(),
            "site_quat": np.ascontiguousarray(m.site_quat, dtype=np.float64).ravel(),
            "actuator_ctrlrange": np.ascontiguousarray(m.actuator_ctrlrange, dtype=np.float64).ravel(),
            "actuator_trnid": np.ascontiguousarray(m.actuator_trnid[:, 0], dtype=np.int64),
            "cam_fovy": np.asarray(m.cam_fovy, dtype=np.float64),
            "dims": np.array([m.nq, m.nv, m.nu, m.nbody, m.ngeom, m.nsite, m.ncam, m.neq], dtype=np.int64),
            "timestep": np.array([m.opt.timestep], dtype=np.float64),
        }

    # ---- physics ---------------------------------------------------------------------------------------------
    def reset(self):
        mujoco.mj_resetData(self.m, self.d)

    def forward(self):
        mujoco.mj_forward(self.m, self.d)

    def step(self, n):
        mujoco.mj_step(self.m, self.d, nstep=n)

    def set_geom_rgba(self, geom_id, rgba):
        """Per-episode colours (variations): the model's rgba, which rendering and segmentation read."""
        self.m.geom_rgba[geom_id] = rgba

    def set_geom_size(self, geom_id, size):
        self.m.geom_size[geom_id] = size

    def watch_pairs(self, pairs):
        """Geom pairs whose signed distance every `distances` call reports (RLBench's proximity sensors as
        overlap tests: a distance <= 0 means the two geoms touch or overlap)."""
        self._pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)

    def distances(self):
        """Signed distance of each watched pair (capped at 1 cm above: only overlap matters)."""
        m, d, ft = self.m, self.d, self._fromto
        out = np.empty(len(self._pairs), dtype=np.float64)
        for k, (a, b) in enumerate(self._pairs):
            out[k] = mujoco.mj_geomDistance(m, d, int(a), int(b), 0.01, ft)
        return out

    def geom_distance(self, a, b):
        return mujoco.mj_geomDistance(self.m, self.d, int(a), int(b), 0.01, self._fromto)

    def attach(self, eq_id):
        """Switches a grasp weld on, holding body2 where it is now relative to body1 (the hand)."""
        m, d = self.m, self.d
        b1, b2 = m.eq_obj1id[eq_id], m.eq_obj2id[eq_id]
        r1 = d.xmat[b1].reshape(3, 3)
        rel_pos = r1.T @ (d.xpos[b2] - d.xpos[b1])
        q1inv = np.zeros(4)
        mujoco.mju_negQuat(q1inv, d.xquat[b1])
        rel_quat = np.zeros(4)
        mujoco.mju_mulQuat(rel_quat, q1inv, d.xquat[b2])
        m.eq_data[eq_id, 0:3] = 0.0
        m.eq_data[eq_id, 3:6] = rel_pos
        m.eq_data[eq_id, 6:10] = rel_quat
        m.eq_data[eq_id, 10] = 1.0
        d.eq_active[eq_id] = 1

    def detach(self, eq_id):
        self.d.eq_active[eq_id] = 0

    def eq_active(self):
        return np.asarray(self.d.eq_active, dtype=np.uint8)

    def contacts(self):
        """(ncon, 3) array of geom1, geom2, penetration distance (negative when penetrating)."""
        c = self.d.contact
        n = self.d.ncon
        out = np.empty((n, 3), dtype=np.float64)
        if n:
            out[:, 0:2] = c.geom[:n]
            out[:, 2] = c.dist[:n]
        return out

    def contact_forces(self):
        """(ncon, 9) array of geom1, geom2, penetration distance, then mj_contactForce's 6 components in the
        contact frame (normal force first; tangential and torsional after, as many as the contact's condim)."""
        n = self.d.ncon
        out = np.zeros((n, 9), dtype=np.float64)
        f = np.zeros(6, dtype=np.float64)
        for i in range(n):
            c = self.d.contact[i]
            mujoco.mj_contactForce(self.m, self.d, i, f)
            out[i, 0:2] = c.geom
            out[i, 2] = c.dist
            out[i, 3:9] = f
        return out

    def fk_sites(self, site_ids):
        """FK at self.ik.qpos (written by Rust): per site pos(3), xmat(9), jacp(3*nv), jacr(3*nv), in a
        buffer reused across calls (IK calls this every iteration)."""
        m, d = self.m, self.ik
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        nv = m.nv
        stride = 12 + 6 * nv
        out = self._fk_out.get(len(site_ids))
        if out is None:
            out = self._fk_out[len(site_ids)] = np.zeros(len(site_ids) * stride)
        for k, sid in enumerate(site_ids):
            base = k * stride
            out[base:base + 3] = d.site_xpos[sid]
            out[base + 3:base + 12] = d.site_xmat[sid]
            jacp = out[base + 12:base + 12 + 3 * nv].reshape(3, nv)
            jacr = out[base + 12 + 3 * nv:base + stride].reshape(3, nv)
            mujoco.mj_jacSite(m, d, jacp, jacr, sid)
        return out

    # ---- rendering -------------------------------------------------------------------------------------------
    def setup_render(self, width, height, shadows, reflections, multisample):
        """One offscreen GL context per Sim (so per worker thread). Cheapest faithful settings by default:
        on software GL shadows and multisampling dominate the cost."""
        m = self.m
        m.vis.global_.offwidth = max(int(m.vis.global_.offwidth), width)
        m.vis.global_.offheight = max(int(m.vis.global_.offheight), height)
        m.vis.quality.offsamples = 4 if multisample else 0
        self.width, self.height = width, height
        self._gl = mujoco.GLContext(int(m.vis.global_.offwidth), int(m.vis.global_.offheight))
        self._gl.make_current()
        self.scn = mujoco.MjvScene(m, maxgeom=10000)
        self.opt = mujoco.MjvOption()
        self.pert = mujoco.MjvPerturb()
        self.cam = mujoco.MjvCamera()
        self.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self.ctx = mujoco.MjrContext(m, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.ctx)
        self.scn.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = bool(shadows)
        self.scn.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = bool(reflections)
        self.rect = mujoco.MjrRect(0, 0, width, height)
        extent = m.stat.extent
        self.znear = m.vis.map.znear * extent
        self.zfar = m.vis.map.zfar * extent
        self._rgb = np.empty((height, width, 3), dtype=np.uint8)
        self._depth = np.empty((height, width), dtype=np.float32)

    def close(self):
        """Frees the renderer with its own GL context current. Left to the garbage collector, the MjrContext
        would delete its GL objects (framebuffers, textures: small integer names that every context reuses)
        in whatever context is current on the collecting thread, i.e. another worker's, and corrupt its
        renders."""
        if self._gl is not None:
            self._gl.make_current()
            self.ctx.free()
            self._gl.free()
            self._gl = None

    def render(self, cam_ids, want_rgb, want_depth, want_seg, rgb_out, depth_out, seg_out):
        """Renders each camera once for RGB and depth together (mjr_render then mjr_readPixels), and once more
        for segmentation only if asked. Writes into (V,H,W,3) u8, (V,H,W) f32 metric z-depth (0 = no surface),
        (V,H,W) i32 geom ids (-1 = background). Rows are top-first."""
        self._gl.make_current()
        m, d, scn = self.m, self.d, self.scn
        near, far = self.znear, self.zfar
        for v, cid in enumerate(cam_ids):
            self.cam.fixedcamid = cid
            mujoco.mjv_updateScene(m, d, self.opt, self.pert, self.cam, mujoco.mjtCatBit.mjCAT_ALL, scn)
            if want_rgb or want_depth:
                mujoco.mjr_render(self.rect, scn, self.ctx)
                mujoco.mjr_readPixels(self._rgb if want_rgb else None, self._depth if want_depth else None,
                                      self.rect, self.ctx)
                if want_rgb:
                    rgb_out[v] = self._rgb[::-1]
                if want_depth:
                    raw = self._depth[::-1]
                    # OpenGL depth buffer -> metric distance along the optical axis.
                    z = near / (1.0 - raw * (1.0 - near / far))
                    z[raw >= 1.0] = 0.0
                    depth_out[v] = z
            if want_seg:
                scn.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = True
                scn.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = True
                mujoco.mjr_render(self.rect, scn, self.ctx)
                mujoco.mjr_readPixels(self._rgb, None, self.rect, self.ctx)
                scn.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = False
                scn.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = False
                px = self._rgb[::-1].astype(np.int32)
                idx = px[..., 0] + px[..., 1] * 256 + px[..., 2] * 65536 - 1
                lut = np.full(scn.ngeom + 1, -1, dtype=np.int32)
                for i in range(scn.ngeom):
                    g = scn.geoms[i]
                    if g.objtype == mujoco.mjtObj.mjOBJ_GEOM:
                        lut[i] = g.objid
                idx[(idx < 0) | (idx >= scn.ngeom)] = scn.ngeom
                seg_out[v] = lut[idx]

