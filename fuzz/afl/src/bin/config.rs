//! AFL++ target `config`: see `myograsp::fuzzing::config`.
fn main() {
    afl::fuzz!(|data: &[u8]| myograsp::fuzzing::config(data));
}
