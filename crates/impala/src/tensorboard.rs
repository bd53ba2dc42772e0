//! A minimal TensorBoard event-file writer, so runs can be watched with `tensorboard --logdir`
//! without a Python or protobuf dependency. Format: TFRecord framing (u64 length, masked CRC-32C
//! of the length, the serialized `Event` protobuf, masked CRC-32C of the data), each `Event`
//! holding one `Summary` of `simple_value` scalars; the first record carries `file_version`.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Appends scalar summaries to one `events.out.tfevents.*` file.
pub struct EventWriter {
    path: PathBuf,
    out: BufWriter<File>,
    /// Reused protobuf buffer of one event.
    buf: Vec<u8>,
    /// Reused buffer of one `Summary.Value`.
    value_buf: Vec<u8>,
}

impl EventWriter {
    /// Creates a new event file in `dir` (created if missing) and writes the version record.
    pub fn create(dir: &Path, wall_time: f64) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        let host = std::env::var("HOSTNAME").unwrap_or_else(|_| "localhost".into());
        let name = format!(
            "events.out.tfevents.{}.{}.{}",
            wall_time as u64,
            host,
            std::process::id()
        );
        let path = dir.join(name);
        let out = BufWriter::new(File::create(&path)?);
        let mut w = EventWriter {
            path,
            out,
            buf: Vec::with_capacity(4096),
            value_buf: Vec::with_capacity(256),
        };
        w.buf.clear();
        put_double(&mut w.buf, 1, wall_time);
        put_bytes(&mut w.buf, 3, b"brain.Event:2");
        w.write_record()?;
        w.out.flush()?;
        Ok(w)
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes one event at `step` holding every `(tag, value)` scalar.
    pub fn scalars<'a>(
        &mut self,
        step: i64,
        wall_time: f64,
        values: impl IntoIterator<Item = (&'a str, f64)>,
    ) -> std::io::Result<()> {
        self.buf.clear();
        put_double(&mut self.buf, 1, wall_time);
        put_varint_field(&mut self.buf, 2, step as u64);
        // Summary (field 5) = repeated Value (field 1) { tag = 1, simple_value = 2 }.
        let mut summary = std::mem::take(&mut self.value_buf);
        summary.clear();
        for (tag, value) in values {
            let mut v = Vec::with_capacity(tag.len() + 8);
            put_bytes(&mut v, 1, tag.as_bytes());
            put_float(&mut v, 2, value as f32);
            put_bytes(&mut summary, 1, &v);
        }
        put_bytes(&mut self.buf, 5, &summary);
        self.value_buf = summary;
        self.write_record()
    }

    /// Flushes buffered records to the file.
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }

    fn write_record(&mut self) -> std::io::Result<()> {
        let len = (self.buf.len() as u64).to_le_bytes();
        self.out.write_all(&len)?;
        self.out.write_all(&masked_crc(&len).to_le_bytes())?;
        self.out.write_all(&self.buf)?;
        self.out.write_all(&masked_crc(&self.buf).to_le_bytes())
    }
}

/// TFRecord's masked CRC-32C: `((crc >> 15) | (crc << 17)) + 0xa282ead8`.
pub fn masked_crc(data: &[u8]) -> u32 {
    let crc = crc32c::crc32c(data);
    crc.rotate_right(15).wrapping_add(0xa282_ead8)
}

fn put_varint(buf: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        buf.push((v as u8) | 0x80);
        v >>= 7;
    }
    buf.push(v as u8);
}

fn put_varint_field(buf: &mut Vec<u8>, field: u32, v: u64) {
    put_varint(buf, u64::from(field << 3));
    put_varint(buf, v);
}

fn put_double(buf: &mut Vec<u8>, field: u32, v: f64) {
    put_varint(buf, u64::from(field << 3 | 1));
    buf.extend_from_slice(&v.to_le_bytes());
}

fn put_float(buf: &mut Vec<u8>, field: u32, v: f32) {
    put_varint(buf, u64::from(field << 3 | 5));
    buf.extend_from_slice(&v.to_le_bytes());
}

fn put_bytes(buf: &mut Vec<u8>, field: u32, bytes: &[u8]) {
    put_varint(buf, u64::from(field << 3 | 2));
    put_varint(buf, bytes.len() as u64);
    buf.extend_from_slice(bytes);
}

/// One decoded event (for tests and for reading runs back).
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// `Event.wall_time`.
    pub wall_time: f64,
    /// `Event.step`.
    pub step: i64,
    /// `Event.file_version`, if set.
    pub file_version: Option<String>,
    /// `(tag, simple_value)` of the summary.
    pub scalars: Vec<(String, f32)>,
}

/// Reads every record of an event file, checking both CRCs, and decodes the events.
pub fn read_events(path: &Path) -> Result<Vec<Event>, String> {
    let data = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut events = Vec::new();
    let mut at = 0;
    while at < data.len() {
        let header = data.get(at..at + 12).ok_or("truncated record header")?;
        let len_bytes = &header[..8];
        if u32::from_le_bytes(header[8..12].try_into().unwrap()) != masked_crc(len_bytes) {
            return Err(format!("bad length CRC at byte {at}"));
        }
        let len = u64::from_le_bytes(len_bytes.try_into().unwrap()) as usize;
        let body = data
            .get(at + 12..at + 12 + len)
            .ok_or("truncated record body")?;
        let crc = data
            .get(at + 12 + len..at + 16 + len)
            .ok_or("truncated record CRC")?;
        if u32::from_le_bytes(crc.try_into().unwrap()) != masked_crc(body) {
            return Err(format!("bad data CRC at byte {at}"));
        }
        events.push(decode_event(body)?);
        at += 16 + len;
    }
    Ok(events)
}

struct Reader<'a> {
    data: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn varint(&mut self) -> Result<u64, String> {
        let mut v = 0u64;
        for shift in (0..64).step_by(7) {
            let b = *self.data.get(self.at).ok_or("truncated varint")?;
            self.at += 1;
            v |= u64::from(b & 0x7f) << shift;
            if b < 0x80 {
                return Ok(v);
            }
        }
        Err("varint too long".into())
    }
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let s = self
            .data
            .get(self.at..self.at + n)
            .ok_or("truncated field")?;
        self.at += n;
        Ok(s)
    }
    /// Next `(field, wire type, payload)`; varints are returned as their 8 LE bytes.
    fn field(&mut self) -> Result<Option<(u64, u64, Vec<u8>)>, String> {
        if self.at >= self.data.len() {
            return Ok(None);
        }
        let key = self.varint()?;
        let (field, wire) = (key >> 3, key & 7);
        let payload = match wire {
            0 => self.varint()?.to_le_bytes().to_vec(),
            1 => self.take(8)?.to_vec(),
            2 => {
                let n = self.varint()? as usize;
                self.take(n)?.to_vec()
            }
            5 => self.take(4)?.to_vec(),
            w => return Err(format!("unsupported wire type {w}")),
        };
        Ok(Some((field, wire, payload)))
    }
}

fn decode_event(body: &[u8]) -> Result<Event, String> {
    let mut e = Event {
        wall_time: 0.0,
        step: 0,
        file_version: None,
        scalars: Vec::new(),
    };
    let mut r = Reader { data: body, at: 0 };
    while let Some((field, _, p)) = r.field()? {
        match field {
            1 => e.wall_time = f64::from_le_bytes(p[..8].try_into().unwrap()),
            2 => e.step = i64::from_le_bytes(p[..8].try_into().unwrap()),
            3 => e.file_version = Some(String::from_utf8(p).map_err(|e| e.to_string())?),
            5 => {
                let mut s = Reader { data: &p, at: 0 };
                while let Some((1, _, value)) = s.field()? {
                    let mut v = Reader {
                        data: &value,
                        at: 0,
                    };
                    let (mut tag, mut x) = (String::new(), 0.0f32);
                    while let Some((f, _, q)) = v.field()? {
                        match f {
                            1 => tag = String::from_utf8(q).map_err(|e| e.to_string())?,
                            2 => x = f32::from_le_bytes(q[..4].try_into().unwrap()),
                            _ => {}
                        }
                    }
                    e.scalars.push((tag, x));
                }
            }
            _ => {}
        }
    }
    Ok(e)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32c_matches_the_standard_check_value() {
        // CRC-32C check value of "123456789" (RFC 3720, appendix B.4).
        assert_eq!(crc32c::crc32c(b"123456789"), 0xE306_9283);
    }

    #[test]
    fn written_events_parse_back() {
        let dir = tempfile::tempdir().unwrap();
        let mut w = EventWriter::create(dir.path(), 1000.5).unwrap();
        w.scalars(3, 1001.0, [("losses/policy", 1.5), ("perf/fps", 1234.0)])
            .unwrap();
        w.scalars(300, 1002.0, [("charts/learning_rate", 4.8e-4)])
            .unwrap();
        w.flush().unwrap();
        let events = read_events(w.path()).unwrap();
        assert_eq!(events.len(), 3);
        assert_eq!(events[0].file_version.as_deref(), Some("brain.Event:2"));
        assert_eq!(events[0].wall_time, 1000.5);
        assert_eq!(events[1].step, 3);
        assert_eq!(
            events[1].scalars,
            vec![("losses/policy".into(), 1.5), ("perf/fps".into(), 1234.0)]
        );
        assert_eq!(events[2].step, 300);
        assert_eq!(
            events[2].scalars,
            vec![("charts/learning_rate".into(), 4.8e-4f32)]
        );
    }

    #[test]
    fn a_flipped_byte_is_detected() {
        let dir = tempfile::tempdir().unwrap();
        let mut w = EventWriter::create(dir.path(), 1.0).unwrap();
        w.scalars(1, 2.0, [("a", 1.0)]).unwrap();
        w.flush().unwrap();
        let mut data = std::fs::read(w.path()).unwrap();
        let n = data.len();
        data[n - 6] ^= 0x40;
        std::fs::write(w.path(), data).unwrap();
        assert!(read_events(w.path()).unwrap_err().contains("CRC"));
    }

    #[test]
    fn the_framing_matches_a_hand_encoded_record() {
        // Event { wall_time: 0.0, step: 1 }: 09 <8 zero bytes> 10 01.
        let dir = tempfile::tempdir().unwrap();
        let mut w = EventWriter::create(dir.path(), 0.0).unwrap();
        w.scalars(1, 0.0, []).unwrap();
        w.flush().unwrap();
        let data = std::fs::read(w.path()).unwrap();
        let first_len = u64::from_le_bytes(data[..8].try_into().unwrap()) as usize;
        let second = &data[16 + first_len..];
        let body = [&[0x09u8][..], &[0; 8], &[0x10, 0x01], &[0x2a, 0x00]].concat();
        assert_eq!(
            u64::from_le_bytes(second[..8].try_into().unwrap()),
            body.len() as u64
        );
        assert_eq!(&second[12..12 + body.len()], &body[..]);
    }
}
