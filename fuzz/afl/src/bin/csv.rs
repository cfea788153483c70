//! AFL++ target `csv`: see `myograsp::fuzzing::csv`.
fn main() {
    afl::fuzz!(|data: &[u8]| myograsp::fuzzing::csv(data));
}
