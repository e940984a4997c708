#include "neuroceril/events.hpp"

#include <algorithm>

namespace nc {

EventSummary::EventSummary(long long since, const std::vector<char>& tracked)
    : since_(since), counts_(tracked.size()), spans_(tracked.size()) {
    for (std::size_t i = 0; i < tracked.size(); ++i) spans_[i].tracked = spans_[i].whole = tracked[i] != 0;
}

void EventSummary::track(int connection) {
    Spans& s = spans_.at(connection);
    if (s.tracked) return;
    s.tracked = true;
    s.whole = added_ == 0;
}

void EventSummary::add(const Event& e) {
    ++added_;
    EventCounts& c = counts_[e.connection];
    const bool fresh = e.kind == EventKind::Learn && e.detail == 1;
    if (e.kind == EventKind::Learn) {
        ++c.learnings;
        if (fresh) ++c.fresh;
    } else {
        ++c.retrievals;
    }
    Spans& s = spans_[e.connection];
    if (!s.tracked || e.pattern < 0) return;
    if (!fresh && e.kind != EventKind::Retrieve) return;  // a relearning is no use
    const auto id = static_cast<std::size_t>(e.pattern);
    if (id >= s.slot_of.size()) s.slot_of.resize(std::max(id + 1, 2 * s.slot_of.size()), -1);
    int& slot = s.slot_of[id];
    if (slot < 0) {
        slot = static_cast<int>(s.spans.size());
        s.spans.push_back({e.pattern, -1, -1});
    }
    Lifespan& span = s.spans[slot];
    if (span.born < 0) {
        if (!fresh) return;  // retrieved before it was learned in the window
        span.born = e.t;
    }
    span.last = std::max(span.last, e.t);
}

void EventSummary::restart(long long since) {
    since_ = since;
    added_ = 0;
    std::fill(counts_.begin(), counts_.end(), EventCounts{});
    for (Spans& s : spans_) {
        for (const Lifespan& l : s.spans) s.slot_of[static_cast<std::size_t>(l.pattern)] = -1;
        s.spans.clear();
        s.whole = s.tracked;
    }
}

std::vector<Lifespan> EventSummary::lifespans(int connection) const {
    std::vector<Lifespan> out;
    for (const Lifespan& s : spans_[connection].spans)
        if (s.born >= 0) out.push_back(s);
    std::sort(out.begin(), out.end(), [](const Lifespan& a, const Lifespan& b) { return a.pattern < b.pattern; });
    return out;
}

}  // namespace nc
