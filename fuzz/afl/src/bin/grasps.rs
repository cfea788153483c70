//! AFL++ target `grasps`: see `myograsp::fuzzing::grasps`.
fn main() {
    afl::fuzz!(|data: &[u8]| myograsp::fuzzing::grasps(data));
}
