// Learning and retrieval events, and what a window of them adds up to.
#pragma once

#include <vector>

namespace nc {

// One recorded event: a learning event or an attractor retrieval.
enum class EventKind { Learn = 0, Retrieve = 1 };
struct Event {
    long long t;
    EventKind kind;
    int connection;
    int pattern;   // id within the connection; -1 if the state is no stored pattern
    int detail;    // Learn: 1 if the pattern is new; Retrieve: converge iterations
};

// What one connection's events at or after a timestep add up to (Network::event_counts).
struct EventCounts {
    long long learnings = 0;   // learning events
    long long fresh = 0;       // of them, the ones that learned a new pattern
    long long retrievals = 0;  // converge events
};

// One attractor's lifespan: the timestep it was first learned and the last one at which
// it was learned or retrieved again (Network::lifespans).
struct Lifespan {
    int pattern;
    long long born, last;
};

// The summaries of a window of events, folded one event at a time, so that a run keeps
// no log of its millions of events to read them: the counts per connection and, for the
// connections whose lifespans are tracked, the lifespans of the patterns first learned
// in the window (a pattern retrieved there before it was learned there has none).
class EventSummary {
public:
    EventSummary() = default;
    // An empty window from timestep `since`, over `connections` connections of which
    // those with tracked[i] keep lifespans.
    EventSummary(long long since, const std::vector<char>& tracked);

    void add(const Event& e);
    // Empty again, from timestep `since`: in time proportional to the patterns the
    // window had, not to the ids the connections have given out.
    void restart(long long since);
    // One more connection (the network's connections are numbered in the order added).
    void add_connection() { counts_.emplace_back(); spans_.emplace_back(); }
    // Keep this connection's lifespans from now on; they are whole only if no event
    // was added before (lifespans() then has all of the window's).
    void track(int connection);
    long long since() const { return since_; }
    // The connection's lifespans cover the whole window.
    bool tracks(int connection) const { return spans_[connection].whole; }
    const std::vector<EventCounts>& counts() const { return counts_; }
    // In ascending pattern id.
    std::vector<Lifespan> lifespans(int connection) const;

private:
    struct Spans {
        bool tracked = false, whole = false;
        // Pattern id (dense: a connection numbers its patterns from 0) -> index in spans,
        // in first-seen order; -1 for none.
        std::vector<int> slot_of;
        std::vector<Lifespan> spans;
    };
    long long since_ = 0;
    long long added_ = 0;  // events added
    std::vector<EventCounts> counts_;
    std::vector<Spans> spans_;
};

}  // namespace nc
