#include "neuroceril/events.hpp"

#include <gtest/gtest.h>

using namespace nc;

namespace {

Event learn(long long t, int conn, int pattern, bool fresh) {
    return {t, EventKind::Learn, conn, pattern, fresh ? 1 : 0};
}
Event retrieve(long long t, int conn, int pattern) { return {t, EventKind::Retrieve, conn, pattern, 3}; }

}  // namespace

TEST(EventSummary, CountsEveryConnectionsEvents) {
    EventSummary s(5, {0, 1});
    for (const Event& e : {learn(5, 0, 0, true), learn(6, 0, 0, false), retrieve(7, 0, -1), retrieve(8, 1, 2)})
        s.add(e);
    EXPECT_EQ(s.since(), 5);
    EXPECT_EQ(s.counts()[0].learnings, 2);
    EXPECT_EQ(s.counts()[0].fresh, 1);
    EXPECT_EQ(s.counts()[0].retrievals, 1);
    EXPECT_EQ(s.counts()[1].retrievals, 1);
    EXPECT_TRUE(s.tracks(1));
    EXPECT_FALSE(s.tracks(0));
}

TEST(EventSummary, LifespansStartAtTheFirstLearningInTheWindow) {
    EventSummary s(0, {1});
    s.add(retrieve(1, 0, 7));       // retrieved before it was learned here: not yet born
    s.add(learn(2, 0, 7, true));    // born
    s.add(learn(3, 0, 2, true));
    s.add(learn(4, 0, 2, false));   // a relearning does not extend a lifespan
    s.add(retrieve(9, 0, 7));
    s.add(retrieve(10, 0, 5));      // never learned in the window: no lifespan
    s.add(retrieve(11, 0, -1));     // no stored pattern
    const auto spans = s.lifespans(0);
    ASSERT_EQ(spans.size(), 2u);
    EXPECT_EQ(spans[0].pattern, 2);  // in ascending pattern id
    EXPECT_EQ(spans[0].born, 3);
    EXPECT_EQ(spans[0].last, 3);
    EXPECT_EQ(spans[1].pattern, 7);
    EXPECT_EQ(spans[1].born, 2);
    EXPECT_EQ(spans[1].last, 9);
}

TEST(EventSummary, TrackingAfterTheFirstEventIsNotWhole) {
    EventSummary s(0, {0, 0});
    s.track(0);
    EXPECT_TRUE(s.tracks(0));
    s.add(learn(1, 0, 0, true));
    s.track(1);
    EXPECT_FALSE(s.tracks(1));
    s.add_connection();
    EXPECT_EQ(s.counts().size(), 3u);
    EXPECT_EQ(s.lifespans(0).size(), 1u);
}

TEST(EventSummary, RestartEmptiesTheWindowAndKeepsTracking) {
    EventSummary s(0, {1});
    s.add(learn(1, 0, 40, true));
    s.add(retrieve(2, 0, 3));
    s.restart(10);
    EXPECT_EQ(s.since(), 10);
    EXPECT_EQ(s.counts()[0].learnings, 0);
    EXPECT_EQ(s.counts()[0].retrievals, 0);
    EXPECT_TRUE(s.lifespans(0).empty());
    EXPECT_TRUE(s.tracks(0));
    s.add(retrieve(11, 0, 40));  // learned before the window: no lifespan in it
    s.add(learn(12, 0, 3, true));
    s.add(retrieve(13, 0, 3));
    const auto spans = s.lifespans(0);
    ASSERT_EQ(spans.size(), 1u);
    EXPECT_EQ(spans[0].pattern, 3);
    EXPECT_EQ(spans[0].born, 12);
    EXPECT_EQ(spans[0].last, 13);
}
