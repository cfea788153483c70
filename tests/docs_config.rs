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
