//! Lines of a text input, bounded and numbered right.
//!
//! * A line longer than [`MAX_LINE_BYTES`] is an error naming its line: a
//!   2 GB file of zeros (a sparse file, a binary file given by mistake) or
//!   one 300 MB line would otherwise be buffered whole before any parser
//!   could say what is wrong.
//! * Line numbers come from byte offsets, counting every `\n`: the csv
//!   crate's own numbers drift after blank lines, CRLF line ends and
//!   newlines inside quoted fields.

use std::cell::RefCell;
use std::collections::VecDeque;
use std::io::{self, BufRead, Read};
use std::rc::Rc;

/// The longest line read [bytes]: a row of a log with a thousand columns
/// of full-precision numbers is 25 kB.
pub const MAX_LINE_BYTES: usize = 1 << 20;

#[derive(Debug)]
struct State {
    /// (offset, line) of every line's first byte that is not a line end
    /// (`\r` or `\n`), read but not yet passed by a query.
    starts: VecDeque<(u64, u64)>,
    /// Newlines read so far.
    newlines: u64,
    /// Whether the next content byte starts a line.
    at_line_start: bool,
    /// Bytes read so far.
    read: u64,
    /// Bytes since the last newline.
    since_newline: usize,
    limit: usize,
}

/// Numbers the lines of what a [`NumberedRead`] has read.
#[derive(Clone, Debug)]
pub struct LineNumbers(Rc<RefCell<State>>);

impl LineNumbers {
    /// The 1-based line of the first content at or after byte `offset` (a
    /// record's position: the csv crate puts it at the line end before the
    /// record, or before the blank lines it skipped). Offsets must be asked
    /// in increasing order (rows are read in order).
    pub fn line_at(&self, offset: u64) -> u64 {
        let mut s = self.0.borrow_mut();
        while s.starts.front().is_some_and(|&(at, _)| at < offset) {
            s.starts.pop_front();
        }
        s.starts.front().map_or(s.newlines + 1, |&(_, line)| line)
    }
}

/// A reader that numbers lines and refuses one longer than the limit.
pub struct NumberedRead<R> {
    inner: R,
    state: Rc<RefCell<State>>,
}

impl<R: Read> NumberedRead<R> {
    /// `inner`, with lines limited to [`MAX_LINE_BYTES`]; the numbers are
    /// read through the second value.
    pub fn new(inner: R) -> (Self, LineNumbers) {
        Self::with_limit(inner, MAX_LINE_BYTES)
    }

    /// `inner`, with lines limited to `limit` bytes.
    pub fn with_limit(inner: R, limit: usize) -> (Self, LineNumbers) {
        let state = Rc::new(RefCell::new(State {
            starts: VecDeque::new(),
            newlines: 0,
            at_line_start: true,
            read: 0,
            since_newline: 0,
            limit,
        }));
        (Self { inner, state: state.clone() }, LineNumbers(state))
    }
}

impl<R: Read> Read for NumberedRead<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = self.inner.read(buf)?;
        let mut s = self.state.borrow_mut();
        for (i, &b) in buf[..n].iter().enumerate() {
            if b == b'\n' {
                s.newlines += 1;
                s.at_line_start = true;
                s.since_newline = 0;
            } else {
                if b != b'\r' && s.at_line_start {
                    let (at, line) = (s.read + i as u64, s.newlines + 1);
                    s.starts.push_back((at, line));
                    s.at_line_start = false;
                }
                s.since_newline += 1;
                if s.since_newline > s.limit {
                    let line = s.newlines + 1;
                    return Err(io::Error::new(
                        io::ErrorKind::InvalidData,
                        format!("line {line} is longer than {} bytes: not a text log (or a corrupted one)", s.limit),
                    ));
                }
            }
        }
        s.read += n as u64;
        Ok(n)
    }
}

/// One line of [`next_line`].
#[derive(Debug, PartialEq)]
pub enum Line {
    /// The input ended.
    End,
    /// A line (without its `\n`), in the buffer.
    Text,
    /// A line longer than the limit, skipped without keeping it.
    TooLong,
}

/// Reads the next line into `buf` (cleared first), keeping at most `limit`
/// bytes of it in memory: a longer line is skipped to its end and reported.
pub fn next_line(input: &mut impl BufRead, buf: &mut Vec<u8>, limit: usize) -> io::Result<Line> {
    buf.clear();
    let mut too_long = false;
    let mut any = false;
    loop {
        let chunk = input.fill_buf()?;
        if chunk.is_empty() {
            break;
        }
        any = true;
        let (take, done) = match chunk.iter().position(|&b| b == b'\n') {
            Some(i) => (i + 1, true),
            None => (chunk.len(), false),
        };
        if !too_long {
            let text = &chunk[..if done { take - 1 } else { take }];
            if buf.len() + text.len() > limit {
                too_long = true;
                buf.clear();
            } else {
                buf.extend_from_slice(text);
            }
        }
        input.consume(take);
        if done {
            break;
        }
    }
    Ok(match (any, too_long) {
        (false, _) => Line::End,
        (true, true) => Line::TooLong,
        (true, false) => Line::Text,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fails on: the csv crate's own line numbers (off after a blank line,
    /// a CRLF line end or a newline inside quotes).
    #[test]
    fn line_numbers_count_every_newline() {
        for text in [&b"t,a\r\n1,2\r\n\r\n3,4\r\n\"5\r\n\",6\r\n7,8\r\n"[..], b"t,a\n1,2\n\n3,4\n\"5\n\",6\n7,8\n"] {
            let (read, lines) = NumberedRead::new(text);
            let mut r = csv::ReaderBuilder::new().from_reader(read);
            let mut rec = csv::StringRecord::new();
            let mut found = Vec::new();
            while r.read_record(&mut rec).unwrap() {
                found.push(lines.line_at(rec.position().unwrap().byte()));
            }
            // "1,2" on line 2, "3,4" on line 4 (after a blank line), the quoted
            // newline's record starts on line 5, "7,8" on line 7.
            assert_eq!(found, [2, 4, 5, 7], "{}", String::from_utf8_lossy(text));
        }
    }

    #[test]
    fn a_long_line_is_refused_without_reading_it_all() {
        let zeros = std::io::repeat(0).take(10 << 20);
        let (mut read, _) = NumberedRead::with_limit(zeros, 1000);
        let mut sink = Vec::new();
        let err = read.read_to_end(&mut sink).unwrap_err();
        assert!(err.to_string().contains("line 1 is longer than 1000 bytes"), "{err}");
        assert!(sink.len() < 10_000, "it stopped early: {} bytes read", sink.len());

        let mut input = std::io::BufReader::new(&b"short\nxxxxxxxxxxxxxxxxxxxx\nlast"[..]);
        let mut buf = Vec::new();
        assert_eq!(next_line(&mut input, &mut buf, 10).unwrap(), Line::Text);
        assert_eq!(buf, b"short");
        assert_eq!(next_line(&mut input, &mut buf, 10).unwrap(), Line::TooLong);
        assert_eq!(next_line(&mut input, &mut buf, 10).unwrap(), Line::Text);
        assert_eq!(buf, b"last");
        assert_eq!(next_line(&mut input, &mut buf, 10).unwrap(), Line::End);
    }
}
