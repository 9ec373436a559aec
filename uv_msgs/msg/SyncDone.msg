# A participant of a synchronous run (pacing: sync) is done with the world's sim time up to
# through_ns: it has handled every message of the closed loop up to then and has published
# everything they caused. The world (the simulator) does not step past a round until every
# participant has said so; see docs/sync.md.
#
# stamp: the sim time through_ns (zero while through_ns is -1).
std_msgs/Header header
# The participant's name (the link has two: link/up and link/down).
string node
# True only on the world's own message, which opens the round at through_ns.
bool world
# Sim time, ns, this participant is done through; -1: joined, not done with any time yet.
int64 through_ns
# Sim time, ns, at which it next acts by itself (a controller sample, a message due out of the
# link, a time-out); the world stops there. -1: only when its inputs make it act.
int64 next_ns
# The loop topics it publishes, and how many messages it has published on each since it started
# (a reader has all of them once it has received that many: a done and the data travel on
# different topics, so neither can be trusted to arrive first).
string[] topics
uint64[] sent
# The world's message only: the participants it waits for in this round.
string[] participants
# Before the first round (through_ns = -1) only: the loop topics it reads, and per topic of
# `topics` the subscriptions matched to its publisher (the world starts when every reader that
# takes part is matched, so that no message of the first round is lost to discovery).
string[] inputs
uint32[] matched
# Hello only: per topic of `inputs`, 1 if it is needed only through the round before (an input
# that comes back from downstream: the loop's cycles), else 0.
uint8[] lags
