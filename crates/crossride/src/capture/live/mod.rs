//! Recording a capture as it arrives: the live streams' lines
//! ([`stream`]), the tie of the recorder's clock to the logger's
//! ([`clock`]) and the recording itself ([`recording`]: lines in, the
//! documented MCAP out, chunk by chunk). All of it is synchronous and does
//! no I/O of its own; the `crossride record` and `crossride replay`
//! commands put sockets, timers and signals around it (docs/live.md).
pub mod clock;
pub mod recording;
pub mod stream;

pub use clock::LoggerClock;
pub use recording::{
    seal_at, RecordStats, Recording, StreamGap, StreamKind, SyncFile, SyncState, Synced, Written,
};
pub use stream::{parse_accel_line, parse_nmea_line, AccelLine, MAX_LINE};
