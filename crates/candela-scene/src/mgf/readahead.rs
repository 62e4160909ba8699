//! Reading ahead: a thread per open file reads its logical lines ([`LineReader`]) and splits
//! them into words, in batches, while the parser handles the lines before them. Batches go
//! through a short queue, so memory stays bounded (a few batches of at most
//! [`BATCH_BYTES`] of text per open file) however long the file is. Lines come out in file
//! order with the same numbers, positions and errors as [`LineReader`] gives; a seek (the
//! next instance of an `xf -a` array) stops the thread and starts one at the new position.

use super::error::{ErrorKind, MgfError, Result};
use super::lexer::{parse_flt_bytes, word_spans, LineReader, Pos, Source};
use std::ops::Range;
use std::sync::mpsc::{channel, sync_channel, Receiver, Sender};
use std::thread::JoinHandle;

/// Text per batch (a batch ends after the line that passes it).
pub const BATCH_BYTES: usize = 16 * 1024;
/// Lines per batch at most.
const BATCH_LINES: usize = 1024;
/// Batches read ahead of the parser at most.
const QUEUE: usize = 4;

/// One logical line of a batch.
#[derive(Debug)]
struct Line {
    /// Its text, `Batch::text[start..end]`.
    start: usize,
    end: usize,
    /// Its words end at `Batch::words[..words_end]` (and start after the previous line's).
    words_end: usize,
    /// Number of its first physical line.
    first: usize,
    /// Where the line after it starts.
    next: Pos,
    /// For a `p` or `n` line of three numbers: the numbers.
    numbers: Option<[f64; 3]>,
}

/// Lines read ahead, and the error that stopped the reading if one did.
#[derive(Debug, Default)]
pub struct Batch {
    text: String,
    words: Vec<(usize, usize)>,
    lines: Vec<Line>,
    error: Option<MgfError>,
}

impl Batch {
    /// Number of lines.
    pub fn len(&self) -> usize {
        self.lines.len()
    }

    /// No lines?
    pub fn is_empty(&self) -> bool {
        self.lines.is_empty()
    }

    /// Line `k`: the number of its first physical line, its text and the range of its
    /// words in [`Batch::words`].
    pub fn line(&self, k: usize) -> (usize, &str, Range<usize>) {
        let l = &self.lines[k];
        let wstart = if k == 0 {
            0
        } else {
            self.lines[k - 1].words_end
        };
        (l.first, &self.text[l.start..l.end], wstart..l.words_end)
    }

    /// The words of all lines, in order.
    pub fn words(&self) -> impl Iterator<Item = &str> + '_ {
        self.words.iter().map(|&(a, b)| &self.text[a..b])
    }

    /// The three numbers of line `k` when it is a `p` or `n` line of three valid numbers
    /// (parsed by the reading thread, as [`parse_flt`] parses them).
    pub fn numbers(&self, k: usize) -> Option<[f64; 3]> {
        self.lines[k].numbers
    }

    /// Where the line after line `k` starts.
    pub fn next_pos(&self, k: usize) -> Pos {
        self.lines[k].next
    }

    fn clear(&mut self) {
        self.text.clear();
        self.words.clear();
        self.lines.clear();
        self.error = None;
    }

    /// Reads lines until the batch is full; true when the input ended (or failed).
    fn fill(&mut self, lines: &mut LineReader) -> bool {
        // the lines are gathered as bytes and checked for UTF-8 once, at the end
        let mut text = std::mem::take(&mut self.text).into_bytes();
        text.clear();
        let mut last = false;
        while text.len() < BATCH_BYTES && self.lines.len() < BATCH_LINES {
            let start = text.len();
            match lines.append_raw(&mut text) {
                Ok(Some(first)) => {
                    let w0 = self.words.len();
                    word_spans(&text, start, &mut self.words);
                    let w = &self.words[w0..];
                    let word = |k: usize| &text[w[k].0..w[k].1];
                    let mut numbers = None;
                    if w.len() == 4 && matches!(word(0), b"p" | b"n") {
                        if let (Some(x), Some(y), Some(z)) = (
                            parse_flt_bytes(word(1)),
                            parse_flt_bytes(word(2)),
                            parse_flt_bytes(word(3)),
                        ) {
                            numbers = Some([x, y, z]);
                        }
                    }
                    self.lines.push(Line {
                        start,
                        end: text.len(),
                        words_end: self.words.len(),
                        first,
                        next: lines.pos(),
                        numbers,
                    });
                }
                Ok(None) => {
                    last = true;
                    break;
                }
                Err(e) => {
                    text.truncate(start);
                    self.error = Some(e);
                    last = true;
                    break;
                }
            }
        }
        self.text = match String::from_utf8(text) {
            Ok(s) => s,
            Err(e) => self.lossy(&e.into_bytes()),
        };
        last
    }

    /// The text of the lines with invalid UTF-8 replaced line by line (as
    /// [`LineReader::append_line`] does), their ranges and words set anew.
    fn lossy(&mut self, raw: &[u8]) -> String {
        let mut text = String::with_capacity(raw.len() + 64);
        self.words.clear();
        for l in &mut self.lines {
            let line = String::from_utf8_lossy(&raw[l.start..l.end]);
            l.start = text.len();
            text.push_str(&line);
            l.end = text.len();
            word_spans(text.as_bytes(), l.start, &mut self.words);
            l.words_end = self.words.len();
        }
        text
    }
}

/// The reading thread and its queues.
struct Worker {
    full: Receiver<Batch>,
    empty: Sender<Batch>,
    thread: JoinHandle<Box<dyn Source>>,
}

impl Worker {
    fn start(lines: LineReader) -> std::io::Result<Worker> {
        let (full_tx, full) = sync_channel::<Batch>(QUEUE);
        let (empty, empty_rx) = channel::<Batch>();
        let thread = std::thread::Builder::new()
            .name("mgf-read".into())
            .spawn(move || {
                let mut lines = lines;
                loop {
                    let mut b = empty_rx.try_recv().unwrap_or_default();
                    b.clear();
                    let last = b.fill(&mut lines);
                    // a closed queue: the reader stopped listening (seek or drop)
                    if full_tx.send(b).is_err() || last {
                        break;
                    }
                }
                lines.into_source()
            })?;
        Ok(Worker {
            full,
            empty,
            thread,
        })
    }

    /// Stops the thread (it sees the closed queue at its next batch) and takes the source back.
    fn stop(self) -> Result<Box<dyn Source>> {
        let Worker { full, thread, .. } = self;
        drop(full);
        thread
            .join()
            .map_err(|_| MgfError::with_text(ErrorKind::Io, "the reading thread failed"))
    }
}

/// Reads logical lines, with their words, a few batches ahead of the caller.
pub struct ReadAhead {
    worker: Option<Worker>,
    /// The source, once the thread has read it to its end.
    idle: Option<Box<dyn Source>>,
    /// Why no thread runs, when starting one failed.
    failed: Option<String>,
    /// The error after the lines handed out last.
    pending: Option<MgfError>,
    /// The thread has sent its last batch.
    done: bool,
    pos: Pos,
    seeks: u64,
}

impl ReadAhead {
    /// Reads `src` from its start.
    pub fn new(src: Box<dyn Source>) -> ReadAhead {
        let mut r = ReadAhead {
            worker: None,
            idle: None,
            failed: None,
            pending: None,
            done: false,
            pos: Pos {
                offset: 0,
                lineno: 0,
            },
            seeks: 0,
        };
        r.start(LineReader::new(src));
        r
    }

    fn start(&mut self, lines: LineReader) {
        match Worker::start(lines) {
            Ok(w) => self.worker = Some(w),
            Err(e) => self.failed = Some(format!("cannot start the reading thread: {e}")),
        }
    }

    fn stop(&mut self) -> Result<Option<Box<dyn Source>>> {
        match self.worker.take() {
            Some(w) => w.stop().map(Some),
            None => Ok(self.idle.take()),
        }
    }

    fn no_thread(&self) -> MgfError {
        let why = self.failed.clone().unwrap_or_else(|| "no input".into());
        MgfError::with_text(ErrorKind::Io, why)
    }

    /// Where the next line starts: after the line last passed to [`ReadAhead::set_pos`].
    pub fn pos(&self) -> Pos {
        self.pos
    }

    /// Records that the caller has reached line `k` of `batch` (its position is then the
    /// start of the line after it).
    pub fn set_pos(&mut self, batch: &Batch, k: usize) {
        self.pos = batch.next_pos(k);
    }

    /// Number of seeks so far: when it changes while a batch is being handled, the rest
    /// of the batch is not what follows any more.
    pub fn seeks(&self) -> u64 {
        self.seeks
    }

    /// Goes back to a position from [`ReadAhead::pos`].
    pub fn seek(&mut self, pos: Pos) -> Result<()> {
        let src = self.stop()?.ok_or_else(|| self.no_thread())?;
        let mut lines = LineReader::new(src);
        lines.seek(pos)?;
        self.pending = None;
        self.done = false;
        self.pos = pos;
        self.seeks += 1;
        self.start(lines);
        Ok(())
    }

    /// The next lines, in order, or None at the end. A reading error comes after the
    /// lines before it, at the following call.
    pub fn next_batch(&mut self) -> Result<Option<Batch>> {
        loop {
            if let Some(e) = self.pending.take() {
                self.done = true;
                return Err(e);
            }
            if self.done {
                return Ok(None);
            }
            let Some(w) = &self.worker else {
                self.done = true;
                return Err(self.no_thread());
            };
            match w.full.recv() {
                Ok(mut b) => {
                    self.pending = b.error.take();
                    if !b.is_empty() {
                        return Ok(Some(b));
                    }
                    self.recycle(b);
                }
                // the thread has sent everything, or failed: its end says which
                Err(_) => {
                    self.done = true;
                    if let Some(w) = self.worker.take() {
                        self.idle = Some(w.stop()?);
                    }
                }
            }
        }
    }

    /// Hands a batch back for reuse.
    pub fn recycle(&mut self, batch: Batch) {
        if let Some(w) = &self.worker {
            let _ = w.empty.send(batch);
        }
    }
}

impl Drop for ReadAhead {
    /// Closes the queue and leaves the thread to end at its next batch (not waiting for
    /// it: a thread waiting on a slow pipe must not hold up the caller's error).
    fn drop(&mut self) {
        self.worker.take();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    fn reader(text: &str) -> ReadAhead {
        ReadAhead::new(Box::new(Cursor::new(text.as_bytes().to_vec())))
    }

    /// First line number, text, words and the position after it.
    type Read = (usize, String, Vec<String>, Pos);

    /// Every line.
    fn lines_of(r: &mut ReadAhead) -> Result<Vec<Read>> {
        let mut out = Vec::new();
        while let Some(b) = r.next_batch()? {
            let all: Vec<&str> = b.words().collect();
            for k in 0..b.len() {
                let (n, text, words) = b.line(k);
                let w = all[words].iter().map(|s| s.to_string()).collect();
                out.push((n, text.to_string(), w, b.next_pos(k)));
            }
            r.recycle(b);
        }
        Ok(out)
    }

    #[test]
    fn same_lines_as_the_line_reader() {
        // long enough for several batches
        let mut text = String::new();
        for i in 0..20000 {
            text.push_str(&format!("v a{i} =\n\tp {i} 2 \\\n 3\n\n"));
        }
        let got = lines_of(&mut reader(&text)).unwrap();
        assert!(got.len() > BATCH_LINES);
        let mut r = LineReader::new(Box::new(Cursor::new(text.as_bytes().to_vec())));
        let mut s = String::new();
        let mut k = 0;
        while let Some(n) = r.next_line(&mut s).unwrap() {
            assert_eq!(got[k].0, n);
            assert_eq!(got[k].1, s);
            let w: Vec<&str> = s.split_ascii_whitespace().collect();
            assert_eq!(got[k].2, w);
            assert_eq!(got[k].3, r.pos());
            k += 1;
        }
        assert_eq!(k, got.len());
    }

    #[test]
    fn invalid_utf8_is_replaced_per_line() {
        let mut raw = b"a \xe2\x82 b\nc \\\n\xff d\n".to_vec();
        raw.extend_from_slice("e \u{e9}\n".as_bytes());
        let mut r = ReadAhead::new(Box::new(Cursor::new(raw.clone())));
        let got = lines_of(&mut r).unwrap();
        let mut lr = LineReader::new(Box::new(Cursor::new(raw)));
        let mut s = String::new();
        for g in &got {
            assert_eq!(lr.next_line(&mut s).unwrap(), Some(g.0));
            assert_eq!(g.1, s);
            let w: Vec<&str> = s.split_ascii_whitespace().collect();
            assert_eq!(g.2, w);
        }
        assert_eq!(got.len(), 3);
        assert_eq!(got[1].2, ["c", "\u{fffd}", "d"]);
    }

    #[test]
    fn seek_and_errors() {
        let mut text = String::from("a 1\nb 2\n");
        let mut r = reader(&text);
        let b = r.next_batch().unwrap().unwrap();
        assert_eq!(b.len(), 2);
        r.set_pos(&b, 0);
        let p = r.pos();
        assert_eq!(p.lineno, 1);
        r.seek(p).unwrap();
        assert_eq!(r.seeks(), 1);
        let got = lines_of(&mut r).unwrap();
        assert_eq!(got.len(), 1);
        assert_eq!((got[0].0, got[0].1.as_str()), (2, "b 2"));
        // again, after the end (the thread has finished)
        r.seek(p).unwrap();
        assert_eq!(lines_of(&mut r).unwrap().len(), 1);
        text.push_str(&format!("# {}\n", "x".repeat(5000)));
        let mut r = reader(&text);
        let b = r.next_batch().unwrap().unwrap();
        assert_eq!(b.len(), 2);
        let e = r.next_batch().unwrap_err();
        assert_eq!((e.kind, e.line), (ErrorKind::LineTooLong, 3));
        assert!(r.next_batch().unwrap().is_none());
    }
}
