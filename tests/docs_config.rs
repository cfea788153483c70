//! The configuration documented in docs/configuration.md parses, and equals the defaults
//! (so the page cannot drift from the code).

use std::path::Path;

use myograsp::config::Config;

#[test]
fn documented_configuration_is_the_default() {
    let doc = std::fs::read_to_string("docs/configuration.md").unwrap();
    let start = doc.find("```toml\n").expect("a toml block") + 8;
    let end = start + doc[start..].find("```").expect("block end");
    let cfg = Config::parse(&doc[start..end], Path::new("docs/configuration.md")).unwrap();
    assert_eq!(cfg, Config::default());
}

#[test]
fn shipped_configurations_parse_and_build() {
    for name in ["paper", "recommended", "recommended-500ms"] {
        let path = format!("docs/configs/{name}.toml");
        let cfg = Config::load(Path::new(&path)).unwrap_or_else(|e| panic!("{e}"));
        let w = cfg.signal.windowing(500.0).unwrap();
        cfg.features.build(500.0, w.len, 2).unwrap();
        cfg.grid.axes().unwrap();
    }
}

#[test]
fn the_shipped_recording_protocol_parses_and_schedules() {
    let p = myograsp::record::Protocol::load(Path::new("docs/configs/cues.toml"))
        .unwrap_or_else(|e| panic!("{e}"));
    let phases = p.schedule();
    // 2 MVC (rest + hold) pairs, then 6 repetitions of 6 cues × (rest + hold).
    assert_eq!(phases.len(), 2 * 2 + 6 * 6 * 2);
    let seconds: usize = phases.iter().map(|ph| ph.samples).sum::<usize>() / 500;
    assert_eq!(seconds, 2 * 10 + 36 * 6);
    // The Cyton's: the same schedule at the board's rate.
    let c = myograsp::record::Protocol::load(Path::new("docs/configs/cyton-cues.toml"))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!((c.fs_hz, c.channels), (250.0, 2));
    let input = myograsp::stream::cyton::CytonInput::parse("cyton:/dev/ttyUSB0,channels=1-2")
        .unwrap()
        .unwrap();
    input
        .check_fits("the protocol", c.fs_hz, c.channels)
        .unwrap();
    let samples: usize = c.schedule().iter().map(|ph| ph.samples).sum();
    assert_eq!(samples / 250, seconds);
}

#[test]
fn the_documented_unibo_label_map_resolves_against_the_built_in_library() {
    // docs/cross-session.md's `[hand.labels]` block maps every UniBo class to a grasp the
    // built-in library (docs/configs/grasps.toml) has.
    let doc = std::fs::read_to_string("docs/cross-session.md").unwrap();
    let start = doc.find("```toml\n[hand.labels]").expect("the label map") + 8;
    let end = start + doc[start..].find("```").expect("block end");
    let cfg = Config::parse(&doc[start..end], Path::new("docs/cross-session.md")).unwrap();
    let classes: Vec<String> = (1..=6).map(|c| c.to_string()).collect();
    let library = myograsp::control::GraspLibrary::load(Path::new("docs/configs/grasps.toml"))
        .unwrap_or_else(|e| panic!("{e}"));
    let names: Vec<String> = library.grasps.iter().map(|g| g.name.clone()).collect();
    myograsp::model::grasps::resolve_grasps(&classes, &cfg.hand, Some(&names))
        .unwrap_or_else(|e| panic!("{e}"));
}
