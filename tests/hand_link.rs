//! `myograsp hand` end to end over a real pseudo-terminal pair: the test is the host, types
//! commands, reads the answers, watches a grasp form through `>>HQZ`, stops it, and closes
//! the link (the hand reports the loss and exits non-zero after its safe state). Plus the
//! protocol's property: random bytes never panic the parser and never move a motor.

use crate::common;

use std::io::{Read, Write};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use myograsp::hand::protocol::{parse, Command as HandCommand, Line, LineSplitter, Reply};
use myograsp::hand::system::{HandSetup, HandSystem};
use proptest::prelude::*;
use serialport::SerialPort;

const BIN: &str = env!("CARGO_BIN_EXE_myograsp");

fn read_reply(port: &mut serialport::TTYPort, pending: &mut Vec<u8>) -> String {
    // The host's reader: answers (the help line among them) may be longer than a command.
    let deadline = Instant::now() + Duration::from_secs(5);
    let mut buf = [0u8; 256];
    loop {
        if let Some(i) = pending.iter().position(|&b| b == b'\n') {
            let line: Vec<u8> = pending.drain(..=i).collect();
            return String::from_utf8_lossy(&line).trim_end().to_string();
        }
        assert!(Instant::now() < deadline, "no answer from the hand");
        match port.read(&mut buf) {
            Ok(n) => pending.extend_from_slice(&buf[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(e) => panic!("{e}"),
        }
    }
}

fn ask(port: &mut serialport::TTYPort, pending: &mut Vec<u8>, line: &str) -> String {
    port.write_all(format!("{line}\r\n").as_bytes()).unwrap();
    read_reply(port, pending)
}

#[test]
fn hand_over_a_pty_grasps_reports_and_stops() {
    let (mut master, slave) = serialport::TTYPort::pair().expect("pty pair");
    let slave_name = slave.name().expect("slave name");
    drop(slave);
    {
        use std::os::fd::AsRawFd;
        let fd = master.as_raw_fd();
        // SAFETY: fcntl on a descriptor this test owns; no memory is passed.
        assert_eq!(
            unsafe { libc::fcntl(fd, libc::F_SETFD, libc::FD_CLOEXEC) },
            0
        );
    }
    master.set_timeout(Duration::from_millis(50)).unwrap();
    let mut child = Command::new(BIN)
        .args(["hand", "--port", &slave_name])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let mut split = Vec::new();
    assert!(ask(&mut master, &mut split, "?").starts_with("<<HELP"));
    assert_eq!(
        ask(&mut master, &mut split, ">>HGpowerZ"),
        "<<OK >>HGpowerZ"
    );
    // Garbage is refused with a reason and moves nothing.
    let r = ask(&mut master, &mut split, ">>HGpow er");
    assert!(r.starts_with("<<ERR"), "{r}");
    let r = ask(&mut master, &mut split, ">>HXZ");
    assert!(r.starts_with("<<ERR unknown command"), "{r}");
    // Real time: within a second every used finger is holding about 3 N.
    std::thread::sleep(Duration::from_millis(800));
    let st = ask(&mut master, &mut split, ">>HQZ");
    assert!(
        st.starts_with("<<ST ") && st.contains("grasp=power"),
        "{st}"
    );
    for id in ['a', 'b', 'c', 'd', 'e'] {
        let field = st
            .split(' ')
            .find(|f| f.starts_with(&format!("{id}=")))
            .unwrap();
        let parts: Vec<&str> = field[2..].split(',').collect();
        assert_eq!(parts[0], "holding", "{field}");
        let n: f64 = parts[1].trim_end_matches('N').parse().unwrap();
        assert!((n - 3.0).abs() < 0.2, "{field}");
    }
    assert_eq!(ask(&mut master, &mut split, ">>HCOF"), "<<OK >>HCOF");
    let st = ask(&mut master, &mut split, ">>HQdZ");
    assert!(st.contains("d=stopped"), "{st}");
    assert!(!st.contains("a="), "one finger asked, one answered: {st}");
    // The host goes away: the hand stops everything, says so, and exits non-zero.
    drop(master);
    let deadline = Instant::now() + Duration::from_secs(10);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(
            Instant::now() < deadline,
            "the hand did not notice the lost link"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert!(!status.success());
    assert!(
        err.contains("link lost") && err.contains("safe state"),
        "{err}"
    );
}

proptest! {
    #![proptest_config(common::proptest_config("tests/hand_link.proptest-regressions", 400))]
    #[test]
    fn random_bytes_never_panic_and_never_move_a_motor(bytes in proptest::collection::vec(any::<u8>(), 0..80)) {
        let mut split = LineSplitter::default();
        let mut lines = Vec::new();
        split.push(&bytes, &mut lines);
        split.push(b"\n", &mut lines);
        let mut h = HandSystem::new(HandSetup { threaded: false, ..HandSetup::default() }).unwrap();
        for l in lines {
            if let Line::Text(t) = l {
                match parse(&t) {
                    Ok(cmd) => {
                        // Only a well-formed command may act; one that can move a motor
                        // is exactly re-encodable, so it was not garbage.
                        prop_assert_eq!(parse(cmd.encode().as_bytes()), Ok(cmd.clone()));
                        let _ = h.execute(&cmd);
                    }
                    Err(e) => prop_assert!(!e.0.is_empty()),
                }
            }
        }
        h.run_ticks(20).unwrap();
        // Random bytes virtually never spell a grasp; when they do not, nothing moved.
        let moved = myograsp::control::Finger::ALL.iter().any(|&f| h.plant().joints(f).iter().any(|&q| q > 0.0));
        let acted = bytes.split(|&b| b == b'\n').any(|l| parse(l.strip_suffix(b"\r").unwrap_or(l)).map(|c| c.moves()).unwrap_or(false));
        prop_assert!(!moved || acted, "a motor moved without a valid motion command");
    }
}

#[test]
fn unknown_commands_leave_the_hand_idle() {
    let mut h = HandSystem::new(HandSetup {
        threaded: false,
        ..HandSetup::default()
    })
    .unwrap();
    for line in [
        &b">>HPXXZ"[..],
        b">>HGjuggleZ",
        b">>HTa1,2,3,4Z",
        b">>HFa9Z",
        b">>HFa0Z",
    ] {
        if let Ok(cmd) = parse(line) {
            let r = h.execute(&cmd);
            assert!(
                matches!(r, Reply::Err(_)),
                "{:?} → {r:?}",
                String::from_utf8_lossy(line)
            );
        }
    }
    h.run_for(0.2).unwrap();
    for f in myograsp::control::Finger::ALL {
        assert!(h.plant().joints(f).iter().all(|&q| q == 0.0));
    }
    let _ = HandCommand::Help;
}
