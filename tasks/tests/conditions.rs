//! RLBench's DetectedCondition on real MuJoCo geometry: a cube is detected by a sensor box exactly when it
//! overlaps the box, at every face of the box and at its corners, whatever the cube's yaw.

use nalgebra::{UnitQuaternion, Vector3};
use scenes::{ObjKind, Sim};
use tasks::conditions::{Condition, Detected};

#[test]
fn detection_is_any_overlap_at_the_edges_of_the_sensor_box() {
    let path = scenes::scene_path("test/grasp_cube.xml");
    let mut sim = Sim::load(&path, None).unwrap();
    let (probe, sensor, joint) = (
        sim.model.id(ObjKind::Geom, "probe").unwrap(),
        sim.model.id(ObjKind::Geom, "sensor").unwrap(),
        sim.model.id(ObjKind::Joint, "probe_joint").unwrap(),
    );
    sim.watch_pairs(&[(probe, sensor)]).unwrap();
    let centre = Vector3::new(0.25, 0.30, 0.80);
    let (half, cube) = (Vector3::new(0.05, 0.05, 0.01), 0.02);
    let mut detected = |offset: Vector3<f64>, yaw: f64| {
        sim.set_free_pose(
            joint,
            (centre + offset).into(),
            &UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
        )
        .unwrap();
        sim.forward().unwrap();
        Detected::new(vec![probe], sensor).check(&sim.state().unwrap())
    };
    for axis in 0..3 {
        for side in [-1.0, 1.0] {
            // The cube's face 1 mm inside the sensor's face: detected; 1 mm outside: not.
            let mut inside = Vector3::zeros();
            inside[axis] = side * (half[axis] + cube - 0.001);
            let mut outside = Vector3::zeros();
            outside[axis] = side * (half[axis] + cube + 0.001);
            assert!(
                detected(inside, 0.0),
                "axis {axis} side {side}: 1 mm overlap not detected"
            );
            assert!(
                !detected(outside, 0.0),
                "axis {axis} side {side}: 1 mm gap detected"
            );
        }
    }
    // Past a corner diagonally: the corners of the two boxes 1 mm apart along x and y is not an overlap, and
    // a
    // cube turned 45° reaches 8 mm further toward the corner.
    assert!(!detected(
        Vector3::new(half.x + cube + 0.001, half.y + cube + 0.001, 0.0),
        0.0
    ));
    let reach = cube * std::f64::consts::SQRT_2;
    assert!(
        detected(
            Vector3::new(half.x + reach - 0.002, 0.0, 0.0),
            std::f64::consts::FRAC_PI_4
        ),
        "a turned cube's edge inside"
    );
    assert!(!detected(
        Vector3::new(half.x + reach + 0.002, 0.0, 0.0),
        std::f64::consts::FRAC_PI_4
    ));
    // Wholly inside (the centre of the box) counts too: a proximity sensor sees what is within its volume.
    assert!(detected(Vector3::zeros(), 0.3));
}
