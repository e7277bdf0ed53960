use mujoco_rs::prelude::*;
fn main() {
    let m = MjModel::from_xml_string("<mujoco><worldbody><body><freejoint/><geom size='0.1'/></body></worldbody></mujoco>").unwrap();
    let mut d = MjData::new(&m);
    for _ in 0..10 { d.step(); }
    println!("ok {:?}", d.qpos());
}
