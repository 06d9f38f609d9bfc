//! Fair turns between clients: which waiting frame renders next, and on which pool.
//!
//! There are `slots` render slots, each with its own rayon pool of as many threads as cores.
//! Each client (its client id, else its address: the frame's *owner*) has a queue of waiting
//! frames, and holds at most one slot at a time. When a slot is free, the clients with a
//! waiting frame and no running one take it in round-robin order (a client whose frame has
//! just rendered goes behind every client waiting), the oldest frame of the client first. Frames in
//! different slots render at once, their pools' threads time-shared by the OS, so one
//! client's long frame slows another client's small frame by its share of the cores but
//! never holds it behind: with `slots` ≥ 2, a second client starts at once.

use std::collections::{HashMap, HashSet, VecDeque};
use std::sync::{Arc, Mutex, MutexGuard};

use tokio::sync::oneshot;

/// One waiting frame: its number and where its slot is sent.
#[derive(Debug)]
struct Waiter {
    id: u64,
    send: oneshot::Sender<usize>,
}

/// The free slots, who runs, and who waits in which order.
#[derive(Debug, Default)]
struct State {
    free: Vec<usize>,
    running: HashSet<String>,
    /// The owners with waiting frames, each once, in the order of their next turns.
    order: VecDeque<String>,
    waiting: HashMap<String, VecDeque<Waiter>>,
    next_id: u64,
}

impl State {
    /// Hands free slots to the owners whose turn it is.
    fn dispatch(&mut self) {
        let mut skipped = 0;
        while !self.free.is_empty() && skipped < self.order.len() {
            let Some(owner) = self.order.pop_front() else { break };
            if self.running.contains(&owner) {
                self.order.push_back(owner);
                skipped += 1;
                continue;
            }
            skipped = 0;
            let Some(queue) = self.waiting.get_mut(&owner) else { continue };
            let Some(waiter) = queue.pop_front() else {
                self.waiting.remove(&owner);
                continue;
            };
            if queue.is_empty() {
                self.waiting.remove(&owner);
            } else {
                self.order.push_back(owner.clone());
            }
            let Some(&slot) = self.free.last() else { break };
            // A waiter that has gone (its request timed out or was dropped) takes nothing.
            if waiter.send.send(slot).is_ok() {
                self.free.pop();
                self.running.insert(owner);
            }
        }
    }

    /// Takes waiter `id` of `owner` out of its queue.
    fn forget(&mut self, owner: &str, id: u64) {
        let Some(queue) = self.waiting.get_mut(owner) else { return };
        queue.retain(|w| w.id != id);
        if queue.is_empty() {
            self.waiting.remove(owner);
            self.order.retain(|o| o != owner);
        }
    }

    /// Gives `slot` of `owner` back; the owner, having had its turn, goes behind the others
    /// waiting.
    fn release(&mut self, owner: &str, slot: usize) {
        self.free.push(slot);
        self.running.remove(owner);
        if let Some(i) = self.order.iter().position(|o| o == owner) {
            if let Some(o) = self.order.remove(i) {
                self.order.push_back(o);
            }
        }
        self.dispatch();
    }
}

/// The slots, their pools and the queues (shared by clones of the queue).
#[derive(Debug)]
pub(crate) struct Turns {
    state: Mutex<State>,
    pools: Vec<Option<rayon::ThreadPool>>,
}

impl Turns {
    /// `slots` slots (at least one), each with a pool of as many threads as cores (rayon's
    /// global pool for a slot whose pool could not be started).
    pub(crate) fn new(slots: usize) -> Turns {
        let slots = slots.max(1);
        let pools = (0..slots)
            .map(|s| {
                rayon::ThreadPoolBuilder::new()
                    .thread_name(move |i| format!("voxcast-render-{s}-{i}"))
                    .build()
                    .ok()
            })
            .collect();
        let state = State { free: (0..slots).rev().collect(), ..State::default() };
        Turns { state: Mutex::new(state), pools }
    }

    fn lock(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Queues a frame of `owner`: the returned [`Wait`] gives its [`Turn`].
    pub(crate) fn wait(self: &Arc<Self>, owner: String) -> Wait {
        let (send, receive) = oneshot::channel();
        let mut state = self.lock();
        let id = state.next_id;
        state.next_id += 1;
        let queue = state.waiting.entry(owner.clone()).or_default();
        queue.push_back(Waiter { id, send });
        if queue.len() == 1 {
            state.order.push_back(owner.clone());
        }
        state.dispatch();
        drop(state);
        Wait { turns: self.clone(), owner, id, receive, taken: false }
    }

    /// Owners with a waiting frame (for the tests of the memory kept).
    #[cfg(test)]
    fn owners_waiting(&self) -> usize {
        self.lock().waiting.len()
    }
}

/// A frame waiting for its turn; dropped, it leaves the queue (and gives back a slot sent
/// to it but not taken).
#[derive(Debug)]
pub(crate) struct Wait {
    turns: Arc<Turns>,
    owner: String,
    id: u64,
    receive: oneshot::Receiver<usize>,
    taken: bool,
}

impl Wait {
    /// Waits for the frame's turn (cancel-safe: a `select!` may drop it).
    pub(crate) async fn turn(&mut self) -> Turn {
        let slot = match (&mut self.receive).await {
            Ok(slot) => slot,
            // The sender is only dropped with a slot sent or the waiter forgotten, which
            // the waiter itself does; never here.
            Err(_) => std::future::pending().await,
        };
        self.taken = true;
        Turn { turns: self.turns.clone(), owner: self.owner.clone(), slot }
    }
}

impl Drop for Wait {
    fn drop(&mut self) {
        if self.taken {
            return;
        }
        self.receive.close();
        let mut state = self.turns.lock();
        state.forget(&self.owner, self.id);
        if let Ok(slot) = self.receive.try_recv() {
            state.release(&self.owner, slot);
        }
    }
}

/// A slot held by a frame, given back when dropped.
#[derive(Debug)]
pub(crate) struct Turn {
    turns: Arc<Turns>,
    owner: String,
    slot: usize,
}

impl Turn {
    /// Runs `f` on the slot's pool (its parallel loops use that pool's threads).
    pub(crate) fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        match &self.turns.pools[self.slot] {
            Some(pool) => pool.install(f),
            None => f(),
        }
    }
}

impl Drop for Turn {
    fn drop(&mut self) {
        self.turns.lock().release(&self.owner, self.slot);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    /// The turn of `wait` if it has one now.
    async fn now(wait: &mut Wait) -> Option<Turn> {
        tokio::time::timeout(Duration::from_millis(20), wait.turn()).await.ok()
    }

    #[tokio::test]
    async fn clients_take_turns_round_robin_one_slot_each() {
        let turns = Arc::new(Turns::new(1));
        let mut a1 = turns.wait("a".into());
        let mut a2 = turns.wait("a".into());
        let mut a3 = turns.wait("a".into());
        let mut b1 = turns.wait("b".into());
        let mut c1 = turns.wait("c".into());
        let t = now(&mut a1).await.expect("the first frame runs at once");
        assert!(now(&mut a2).await.is_none() && now(&mut b1).await.is_none());
        drop(t);
        // a has had its turn: b, then c, then a again.
        let t = now(&mut b1).await.expect("b's turn");
        assert!(now(&mut a2).await.is_none());
        drop(t);
        let t = now(&mut c1).await.expect("c's turn");
        drop(t);
        drop(now(&mut a2).await.expect("a's second"));
        drop(now(&mut a3).await.expect("a's third"));
        assert_eq!(turns.owners_waiting(), 0);
    }

    #[tokio::test]
    async fn a_second_client_runs_beside_the_first_and_a_client_holds_one_slot() {
        let turns = Arc::new(Turns::new(2));
        let mut a1 = turns.wait("a".into());
        let mut a2 = turns.wait("a".into());
        let mut b1 = turns.wait("b".into());
        let ta = now(&mut a1).await.expect("a runs");
        let tb = now(&mut b1).await.expect("b runs beside it");
        assert!(now(&mut a2).await.is_none(), "a's second waits for its first");
        drop(tb);
        assert!(now(&mut a2).await.is_none(), "still: a slot is free, but a runs");
        drop(ta);
        drop(now(&mut a2).await.expect("now"));
    }

    #[tokio::test]
    async fn a_waiter_that_leaves_gives_its_place_and_any_slot_back() {
        let turns = Arc::new(Turns::new(1));
        let mut a = turns.wait("a".into());
        let ta = now(&mut a).await.expect("a runs");
        let gone = turns.wait("b".into());
        let mut c = turns.wait("c".into());
        drop(gone);
        drop(ta);
        drop(now(&mut c).await.expect("c, b having left"));
        // A slot sent to a waiter that never took it comes back.
        let sent = turns.wait("d".into());
        drop(sent);
        let mut e = turns.wait("e".into());
        drop(now(&mut e).await.expect("the slot came back"));
        assert_eq!(turns.owners_waiting(), 0);
        let state = turns.lock();
        assert_eq!(state.free.len(), 1);
        assert!(state.order.is_empty() && state.running.is_empty());
    }
}
