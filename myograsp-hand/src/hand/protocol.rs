//! The hand's ASCII command protocol: the thesis's master commands (`>>HP<task>Z`,
//! `>>HC…` stop / run / reset) extended with what a live classifier needs (a grasp by name,
//! per-finger set points and force, status, emergency stop). One command per line; every
//! line is answered `<<OK …`, `<<ST …` or `<<ERR <reason>`. The parser is strict: anything
//! it does not recognise exactly is an error and changes nothing. See `docs/protocol.md`.

use std::fmt;

use crate::control::Finger;

/// Longest accepted line, bytes (without the line end).
pub const MAX_LINE: usize = 64;

/// A host → hand command.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    /// `>>HP<task>Z`: a thesis task (GB, PP, TP, KP, WO) by the fuzzy controller.
    Task(String),
    /// `>>HCOF`: stop every actuator.
    StopAll,
    /// `>>HC<id>F`: stop one finger.
    Stop(Finger),
    /// `>>HCON`: run every finger again (also releases the emergency stop).
    RunAll,
    /// `>>HC<id>N`: run one finger again.
    Run(Finger),
    /// `>>HCRT`: reset the master and every finger.
    ResetAll,
    /// `>>HCRE`: reset every finger.
    ResetFingers,
    /// `>>HC<id>R`: reset one finger.
    Reset(Finger),
    /// `>>HG<name>Z`: form a grasp from the library (`rest` / `open` opens the hand).
    Grasp(String),
    /// `>>HT<id><p1>,<p2>,<p3>[,<p4>]Z`: set points of one finger, 10-bit position units.
    Targets(Finger, Vec<u16>),
    /// `>>HF<id><newtons>Z`: the force target of one finger, N.
    Force(Finger, f64),
    /// `>>HQZ` / `>>HQ<id>Z`: status of the hand or one finger.
    Status(Option<Finger>),
    /// `>>HEZ`: emergency stop, latched until `>>HCON` or `>>HCRT`.
    EmergencyStop,
    /// `?`: the command list.
    Help,
}

/// Why a line was refused.
#[derive(Clone, Debug, PartialEq)]
pub struct ProtocolError(pub String);

impl fmt::Display for ProtocolError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

fn err<T>(m: impl Into<String>) -> Result<T, ProtocolError> {
    Err(ProtocolError(m.into()))
}

fn finger(c: u8) -> Result<Finger, ProtocolError> {
    Finger::from_id(c as char)
        .ok_or_else(|| ProtocolError(format!("unknown finger `{}` (a–e)", c.escape_ascii())))
}

fn name_ok(s: &[u8]) -> bool {
    crate::control::grasps::is_grasp_name(s)
}

/// Parses one line (without its line end).
pub fn parse(line: &[u8]) -> Result<Command, ProtocolError> {
    if line.len() > MAX_LINE {
        return err(format!("line longer than {MAX_LINE} bytes"));
    }
    if let Some(bad) = line.iter().find(|c| !(c.is_ascii_graphic() || **c == b' ')) {
        return err(format!("byte 0x{bad:02x} is not printable ASCII"));
    }
    if line == b"?" {
        return Ok(Command::Help);
    }
    let Some(body) = line.strip_prefix(b">>H") else {
        return err("a command starts with `>>H` (`?` lists them)");
    };
    let (&kind, rest) = body
        .split_first()
        .ok_or_else(|| ProtocolError("empty command after `>>H`".into()))?;
    let z = |r: &'static str| -> Result<&[u8], ProtocolError> {
        rest.strip_suffix(b"Z")
            .ok_or_else(|| ProtocolError(format!("{r} ends with `Z`")))
    };
    match kind {
        b'P' => {
            let t = z("`>>HP<task>Z`")?;
            if t.len() == 2 && t.iter().all(u8::is_ascii_uppercase) {
                Ok(Command::Task(String::from_utf8_lossy(t).into_owned()))
            } else {
                err("a task is two capital letters: GB, PP, TP, KP or WO")
            }
        }
        b'C' => match rest {
            b"OF" => Ok(Command::StopAll),
            b"ON" => Ok(Command::RunAll),
            b"RT" => Ok(Command::ResetAll),
            b"RE" => Ok(Command::ResetFingers),
            [id, op] => {
                let f = finger(*id)?;
                match op {
                    b'F' => Ok(Command::Stop(f)),
                    b'N' => Ok(Command::Run(f)),
                    b'R' => Ok(Command::Reset(f)),
                    _ => err(format!(
                        "unknown finger command `{}` (F stop, N run, R reset)",
                        op.escape_ascii()
                    )),
                }
            }
            _ => err("`>>HC` takes OF, ON, RT, RE or <id>F / <id>N / <id>R"),
        },
        b'G' => {
            let n = z("`>>HG<grasp>Z`")?;
            if name_ok(n) {
                Ok(Command::Grasp(String::from_utf8_lossy(n).into_owned()))
            } else {
                err("a grasp name is 1–32 letters, digits, `-` or `_`")
            }
        }
        b'T' => {
            let t = z("`>>HT<id><p1>,<p2>,<p3>[,<p4>]Z`")?;
            let (&id, nums) = t
                .split_first()
                .ok_or_else(|| ProtocolError("`>>HT` needs a finger id".into()))?;
            let f = finger(id)?;
            let text = std::str::from_utf8(nums).map_err(|_| ProtocolError("not ASCII".into()))?;
            let mut v = Vec::new();
            for part in text.split(',') {
                if part.is_empty() || part.len() > 4 || !part.bytes().all(|c| c.is_ascii_digit()) {
                    return err(format!("set point `{part}` is not a number 0–1023"));
                }
                let p: u16 = part
                    .parse()
                    .map_err(|_| ProtocolError(format!("set point `{part}`")))?;
                if p > crate::control::POSITION_FULL_SCALE {
                    return err(format!("set point {p} above 1023"));
                }
                v.push(p);
            }
            if v.len() != f.joints() {
                return err(format!(
                    "finger {} takes {} set points, got {}",
                    f.id(),
                    f.joints(),
                    v.len()
                ));
            }
            Ok(Command::Targets(f, v))
        }
        b'F' => {
            let t = z("`>>HF<id><newtons>Z`")?;
            let (&id, num) = t
                .split_first()
                .ok_or_else(|| ProtocolError("`>>HF` needs a finger id".into()))?;
            let f = finger(id)?;
            let text = std::str::from_utf8(num).map_err(|_| ProtocolError("not ASCII".into()))?;
            let ok = !text.is_empty()
                && text.len() <= 6
                && text.bytes().all(|c| c.is_ascii_digit() || c == b'.')
                && text.bytes().filter(|&c| c == b'.').count() <= 1
                // At most two decimals (0.01 N), so that the encoding of what was parsed
                // parses back to the same command (the fuzzer found `.25334`, whose
                // encoding `0.25334` is longer than a force may be).
                && text.split('.').nth(1).is_none_or(|d| d.len() <= 2);
            match text.parse::<f64>() {
                Ok(n) if ok && n.is_finite() => Ok(Command::Force(f, n)),
                _ => err(format!(
                    "force `{text}` is not a number of newtons like 2.5 (at most two decimals)"
                )),
            }
        }
        b'Q' => {
            let t = z("`>>HQ[<id>]Z`")?;
            match t {
                [] => Ok(Command::Status(None)),
                [id] => Ok(Command::Status(Some(finger(*id)?))),
                _ => err("`>>HQZ` or `>>HQ<id>Z`"),
            }
        }
        b'E' => match rest {
            b"Z" => Ok(Command::EmergencyStop),
            _ => err("emergency stop is `>>HEZ`"),
        },
        b'a'..=b'e' if matches!(rest.first(), Some(b'U' | b'V' | b'w' | b'r')) => {
            err("EEPROM and flash access is not supported by this hand")
        }
        _ => err(format!(
            "unknown command `>>H{}` (`?` lists them)",
            (kind as char).escape_default()
        )),
    }
}

impl Command {
    /// The line for this command (without the line end).
    pub fn encode(&self) -> String {
        match self {
            Command::Task(t) => format!(">>HP{t}Z"),
            Command::StopAll => ">>HCOF".into(),
            Command::Stop(f) => format!(">>HC{}F", f.id()),
            Command::RunAll => ">>HCON".into(),
            Command::Run(f) => format!(">>HC{}N", f.id()),
            Command::ResetAll => ">>HCRT".into(),
            Command::ResetFingers => ">>HCRE".into(),
            Command::Reset(f) => format!(">>HC{}R", f.id()),
            Command::Grasp(g) => format!(">>HG{g}Z"),
            Command::Targets(f, v) => {
                let s: Vec<String> = v.iter().map(|p| p.to_string()).collect();
                format!(">>HT{}{}Z", f.id(), s.join(","))
            }
            Command::Force(f, n) => format!(">>HF{}{}Z", f.id(), n),
            Command::Status(None) => ">>HQZ".into(),
            Command::Status(Some(f)) => format!(">>HQ{}Z", f.id()),
            Command::EmergencyStop => ">>HEZ".into(),
            Command::Help => "?".into(),
        }
    }

    /// Whether the command can move a motor (used by the link's safety checks).
    pub fn moves(&self) -> bool {
        matches!(
            self,
            Command::Task(_)
                | Command::Grasp(_)
                | Command::Targets(..)
                | Command::Force(..)
                | Command::RunAll
                | Command::Run(_)
        )
    }
}

/// The help text `?` answers with (one line).
pub const HELP: &str = "<<HELP >>HP<GB|PP|TP|KP|WO>Z task; >>HG<grasp>Z grasp; >>HT<id><p1>,<p2>,<p3>[,<p4>]Z set points; >>HF<id><N>Z force; >>HQ[<id>]Z status; >>HEZ emergency stop; >>HCOF/>>HC<id>F stop; >>HCON/>>HC<id>N run; >>HCRT/>>HCRE/>>HC<id>R reset";

/// A hand → host answer.
#[derive(Clone, Debug, PartialEq)]
pub enum Reply {
    /// `<<OK <command>`.
    Ok(String),
    /// `<<ST <fields>`.
    Status(String),
    /// `<<ERR <reason>`.
    Err(String),
    /// `<<HELP …`.
    Help(String),
}

impl Reply {
    /// The line (without the line end).
    pub fn encode(&self) -> String {
        match self {
            Reply::Ok(c) => format!("<<OK {c}"),
            Reply::Status(s) => format!("<<ST {s}"),
            Reply::Err(r) => format!("<<ERR {r}"),
            Reply::Help(h) => h.clone(),
        }
    }

    /// Parses an answer line.
    pub fn parse(line: &str) -> Result<Reply, ProtocolError> {
        if let Some(r) = line.strip_prefix("<<OK ") {
            Ok(Reply::Ok(r.to_string()))
        } else if let Some(r) = line.strip_prefix("<<ST ") {
            Ok(Reply::Status(r.to_string()))
        } else if let Some(r) = line.strip_prefix("<<ERR ") {
            Ok(Reply::Err(r.to_string()))
        } else if line.starts_with("<<HELP") {
            Ok(Reply::Help(line.to_string()))
        } else {
            err(format!("not an answer: `{}`", line.escape_debug()))
        }
    }
}

/// Splits a byte stream into lines of at most [`MAX_LINE`] bytes. `\n` ends a line and a
/// `\r` before it is dropped; an over-long line is reported once and skipped to its end.
#[derive(Debug, Default)]
pub struct LineSplitter {
    buf: Vec<u8>,
    overflow: bool,
}

/// One item from [`LineSplitter`].
#[derive(Debug, PartialEq)]
pub enum Line {
    /// A complete line.
    Text(Vec<u8>),
    /// A line that was longer than the limit (its bytes are dropped).
    TooLong,
}

impl LineSplitter {
    /// Feeds bytes; complete lines go to `out`.
    pub fn push(&mut self, bytes: &[u8], out: &mut Vec<Line>) {
        for &b in bytes {
            if b == b'\n' {
                if self.overflow {
                    out.push(Line::TooLong);
                } else {
                    let mut l = std::mem::take(&mut self.buf);
                    if l.last() == Some(&b'\r') {
                        l.pop();
                    }
                    out.push(Line::Text(l));
                }
                self.buf.clear();
                self.overflow = false;
            } else if !self.overflow {
                if self.buf.len() > MAX_LINE {
                    self.overflow = true;
                    self.buf.clear();
                } else {
                    self.buf.push(b);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_command_round_trips() {
        let cmds = vec![
            Command::Task("GB".into()),
            Command::StopAll,
            Command::Stop(Finger::Ring),
            Command::RunAll,
            Command::Run(Finger::Thumb),
            Command::ResetAll,
            Command::ResetFingers,
            Command::Reset(Finger::Index),
            Command::Grasp("palm-up".into()),
            Command::Targets(Finger::Middle, vec![160, 160, 370]),
            Command::Targets(Finger::Thumb, vec![50, 117, 31, 145]),
            Command::Force(Finger::Index, 2.5),
            Command::Status(None),
            Command::Status(Some(Finger::Little)),
            Command::EmergencyStop,
            Command::Help,
        ];
        for c in cmds {
            let line = c.encode();
            assert_eq!(parse(line.as_bytes()), Ok(c.clone()), "{line}");
        }
        // What a person types parses to a command whose encoding parses back to it.
        for typed in [&b">>HFd.25Z"[..], b">>HFd3Z", b">>HFd999.99Z", b">>HFd2.Z"] {
            let c = parse(typed).unwrap();
            assert_eq!(parse(c.encode().as_bytes()), Ok(c.clone()), "{c:?}");
        }
        for r in [
            Reply::Ok(">>HCOF".into()),
            Reply::Err("x".into()),
            Reply::Status("t=1".into()),
        ] {
            assert_eq!(Reply::parse(&r.encode()), Ok(r.clone()));
        }
    }

    #[test]
    fn garbled_commands_are_refused_with_a_reason() {
        for (line, want) in [
            (&b">>HPGB"[..], "ends with `Z`"),
            (b">>HPgbZ", "two capital letters"),
            (b">>HCxF", "unknown finger"),
            (b">>HCaQ", "unknown finger command"),
            (b">>HTd1,2Z", "takes 3 set points"),
            (b">>HTd1,2,5000Z", "above 1023"),
            (b">>HTd1,,2Z", "not a number"),
            (b">>HFd-1Z", "not a number"),
            (b">>HFdNaNZ", "not a number"),
            (b">>HFd.25334Z", "at most two decimals"),
            (b">>HGpo wer Z", "grasp name"),
            (b"HCOF", "starts with `>>H`"),
            (b">>HdU0010e", "not supported"),
            (b">>HZ", "unknown command"),
            (b">>H\xff", "not printable"),
        ] {
            let e = parse(line).unwrap_err().0;
            assert!(e.contains(want), "{:?}: {e}", String::from_utf8_lossy(line));
        }
    }

    #[test]
    fn splitter_handles_crlf_and_overlong_lines() {
        let mut s = LineSplitter::default();
        let mut out = Vec::new();
        s.push(b">>HCOF\r\n>>HQ", &mut out);
        s.push(b"Z\n", &mut out);
        let long = vec![b'x'; 200];
        s.push(&long, &mut out);
        s.push(b"\n>>HCON\n", &mut out);
        assert_eq!(
            out,
            vec![
                Line::Text(b">>HCOF".to_vec()),
                Line::Text(b">>HQZ".to_vec()),
                Line::TooLong,
                Line::Text(b">>HCON".to_vec())
            ]
        );
    }
}
