//! What the processes say to one another: pixels for the compositing ([`MpiLink`]), rank
//! 0's command line, and the agreement on failures that keeps one rank's error from leaving
//! the others waiting ([`agree`]).

use std::fmt;

use mpi::collective::{CommunicatorCollectives, Root};
use mpi::point_to_point::{Destination, Source};
use mpi::topology::{Communicator, SimpleCommunicator};

use voxcast::render::distributed::Link;

/// The compositing's link over MPI, counting the bytes this process sends.
pub struct MpiLink<'a> {
    world: &'a SimpleCommunicator,
    /// Bytes sent so far.
    pub sent: u64,
}

impl<'a> MpiLink<'a> {
    /// The link among `world`'s processes.
    pub fn new(world: &'a SimpleCommunicator) -> Self {
        MpiLink { world, sent: 0 }
    }
}

impl Link for MpiLink<'_> {
    fn rank(&self) -> usize {
        self.world.rank() as usize
    }
    fn size(&self) -> usize {
        self.world.size() as usize
    }
    fn send(&mut self, to: usize, data: &[f32]) {
        self.world.process_at_rank(to as i32).send(data);
        self.sent += 4 * data.len() as u64;
    }
    fn receive(&mut self, from: usize, len: usize) -> Vec<f32> {
        let mut buf = vec![0f32; len];
        self.world.process_at_rank(from as i32).receive_into(&mut buf[..]);
        buf
    }
    fn exchange(&mut self, with: usize, data: &[f32], len: usize) -> Vec<f32> {
        let mut buf = vec![0f32; len];
        let partner = self.world.process_at_rank(with as i32);
        mpi::point_to_point::send_receive_into(data, &partner, &mut buf[..], &partner);
        self.sent += 4 * data.len() as u64;
        buf
    }
}

/// Rank 0's command line, on every rank (so that every rank parses the same options).
pub fn broadcast_args(world: &SimpleCommunicator) -> Vec<String> {
    let root = world.process_at_rank(0);
    let mut bytes: Vec<u8> = Vec::new();
    if world.rank() == 0 {
        bytes = std::env::args().collect::<Vec<_>>().join("\0").into_bytes();
    }
    let mut len = bytes.len() as u64;
    root.broadcast_into(&mut len);
    bytes.resize(len as usize, 0);
    root.broadcast_into(&mut bytes[..]);
    String::from_utf8_lossy(&bytes).split('\0').map(str::to_string).collect()
}

/// A failure of one or more ranks, known to every rank.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Failure {
    /// The first rank that failed.
    pub rank: usize,
    /// How many ranks there are.
    pub size: usize,
    /// Its cause.
    pub cause: String,
    /// How many other ranks failed.
    pub others: usize,
    /// True on the one rank that reports it (rank 0, or the rank whose own failure it is
    /// when the others are not told).
    pub reported_here: bool,
}

impl Failure {
    /// A failure of this rank alone (after the last agreement: rank 0 writing the image).
    pub fn local(world: &SimpleCommunicator, cause: String) -> Self {
        let (rank, size) = (world.rank() as usize, world.size() as usize);
        Failure { rank, size, cause, others: 0, reported_here: true }
    }
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "rank {} of {}: {}", self.rank, self.size, self.cause)?;
        match self.others {
            0 => Ok(()),
            1 => write!(f, " (and 1 more rank failed)"),
            n => write!(f, " (and {n} more ranks failed)"),
        }
    }
}

/// The longest cause a rank tells the others, in bytes.
const CAUSE_BYTES: usize = 1000;

/// Every rank's `result` of the same step: `Ok` on every rank where all succeeded, else the
/// first failure on every rank — so that no rank goes on to wait for one that stopped.
pub fn agree<T>(world: &SimpleCommunicator, result: Result<T, String>) -> Result<T, Failure> {
    let size = world.size() as usize;
    let mut mine = vec![0u8; CAUSE_BYTES + 2];
    if let Err(cause) = &result {
        let mut end = cause.len().min(CAUSE_BYTES);
        while !cause.is_char_boundary(end) {
            end -= 1;
        }
        mine[0] = 1;
        mine[1..=end].copy_from_slice(&cause.as_bytes()[..end]);
    }
    let mut all = vec![0u8; (CAUSE_BYTES + 2) * size];
    world.all_gather_into(&mine[..], &mut all[..]);
    let failed: Vec<(usize, String)> = all
        .chunks_exact(CAUSE_BYTES + 2)
        .enumerate()
        .filter(|(_, c)| c[0] == 1)
        .map(|(rank, c)| {
            let text = &c[1..];
            let end = text.iter().position(|&b| b == 0).unwrap_or(text.len());
            (rank, String::from_utf8_lossy(&text[..end]).into_owned())
        })
        .collect();
    match (result, failed.first()) {
        (Ok(value), None) => Ok(value),
        (_, Some((rank, cause))) => Err(Failure {
            rank: *rank,
            size,
            cause: cause.clone(),
            others: failed.len() - 1,
            reported_here: world.rank() == 0,
        }),
        (Err(cause), None) => Err(Failure::local(world, cause)),
    }
}
