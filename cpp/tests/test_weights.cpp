#include "neuroceril/network.hpp"

#include <gtest/gtest.h>

using namespace nc;

namespace {

// Two identical networks except for the representation of one hetero connection.
struct Pair {
    Network net;
    explicit Pair(const std::string& rep, uint64_t seed = 11) : net(seed) {
        RegionSpec a{"a", 300};
        RegionSpec b{"b", 200};
        RegionSpec c{"ctx", 300, Activation::Heaviside, 0.2};
        net.add_region(a);
        net.add_region(b);
        net.add_region(c);
        ConnectionSpec s;
        s.name = "ab";
        s.sources = {"a"};
        s.target = "b";
        s.representation = rep == "dense" ? Representation::Dense : Representation::LowRank;
        net.add_connection(s);
    }
};

}  // namespace

TEST(Weights, LowRankAndDenseGiveTheSameMatrixAndOutputs) {
    Pair d("dense"), l("lowrank");
    Rng rng(77);
    for (int k = 0; k < 40; ++k) {
        Vec x = rng.pattern(300, Activation::Sign, 0, 1);
        Vec y = rng.pattern(200, Activation::Sign, 0, 1);
        Vec c = rng.pattern(300, Activation::Heaviside, 0.2, 1);
        for (Pair* p : {&d, &l}) {
            p->net.region("a").set_output(x);
            p->net.region("b").set_output(y);
            p->net.region("ctx").set_output(c);
            Mask m = Mask::from_state(c);
            p->net.connection("ab").learn(k % 3 == 0 ? &m : nullptr, nullptr, false, false);
        }
    }
    EXPECT_FALSE(l.net.connection("ab").weights().is_dense());
    const Mat Wd = d.net.connection("ab").weights().to_dense();
    const Mat Wl = l.net.connection("ab").weights().to_dense();
    EXPECT_LT((Wd - Wl).cwiseAbs().maxCoeff(), 1e-5f);
    for (int k = 0; k < 10; ++k) {
        Vec x = rng.pattern(300, Activation::Sign, 0, 1);
        d.net.region("a").set_output(x);
        l.net.region("a").set_output(x);
        EXPECT_LT((d.net.connection("ab").compute(nullptr, nullptr) - l.net.connection("ab").compute(nullptr, nullptr))
                      .cwiseAbs()
                      .maxCoeff(),
                  1e-4f);
    }
}

TEST(Weights, RelearningAnInputMergesIntoOneTerm) {
    Pair l("lowrank");
    Rng rng(1);
    Vec x = rng.pattern(300, Activation::Sign, 0, 1);
    l.net.region("a").set_output(x);
    for (int k = 0; k < 5; ++k) {
        l.net.region("b").set_output(rng.pattern(200, Activation::Sign, 0, 1));
        l.net.connection("ab").learn(nullptr, nullptr, false, false);
    }
    EXPECT_EQ(l.net.connection("ab").weights().rank(), 1);
    EXPECT_EQ(l.net.connection("ab").stats().patterns, 1);
}

TEST(Weights, StoreEraseOverwritesTheOldTarget) {
    for (const char* rep : {"dense", "lowrank"}) {
        Pair p(rep);
        Rng rng(2);
        Vec x = rng.pattern(300, Activation::Sign, 0, 1);
        Vec y1 = rng.pattern(200, Activation::Sign, 0, 1);
        Vec y2 = rng.pattern(200, Activation::Sign, 0, 1);
        p.net.region("a").set_output(x);
        p.net.region("b").set_output(y1);
        p.net.connection("ab").learn(nullptr, nullptr, false, false);
        Vec h = p.net.connection("ab").compute(nullptr, nullptr);
        EXPECT_LT((h - y1).cwiseAbs().maxCoeff(), 1e-4f) << rep;
        p.net.region("b").set_output(y2);
        p.net.connection("ab").learn(nullptr, nullptr, false, false);
        h = p.net.connection("ab").compute(nullptr, nullptr);
        // Exactly the new target, and nothing of the old one left.
        EXPECT_LT((h - y2).cwiseAbs().maxCoeff(), 1e-4f) << rep;
        EXPECT_NEAR(h.dot(y1) / 200.0f, y2.dot(y1) / 200.0f, 1e-4f) << rep;
    }
}

TEST(Weights, AutoRepresentationTurnsDenseWhenCheaper) {
    Network net(4);
    net.add_region(RegionSpec{"s", 64});
    ConnectionSpec c;
    c.name = "ss";
    c.sources = {"s"};
    c.target = "s";
    c.kind = ConnKind::Auto;
    net.add_connection(c);
    Connection& conn = net.connection("ss");
    EXPECT_FALSE(conn.weights().is_dense());
    Rng rng(8);
    std::vector<Vec> pats;
    for (int k = 0; k < 60 && !conn.weights().is_dense(); ++k) {
        pats.push_back(rng.pattern(64, Activation::Sign, 0, 1));
        net.region("s").set_output(pats.back());
        conn.learn(nullptr, nullptr, false, false);
    }
    EXPECT_TRUE(conn.weights().is_dense());
    // No self-connections survive the switch.
    EXPECT_EQ(conn.weights().to_dense().diagonal().cwiseAbs().maxCoeff(), 0.0f);
}

TEST(Weights, FlashStoresEveryPairExactly) {
    for (const char* rep : {"dense", "lowrank"}) {
        Pair p(rep);
        Rng rng(5);
        const int P = 120;
        Mat X(300, P), Y(200, P);
        for (int i = 0; i < P; ++i) {
            X.col(i) = rng.pattern(300, Activation::Sign, 0, 1);
            Y.col(i) = rng.pattern(200, Activation::Sign, 0, 1);
        }
        p.net.connection("ab").flash(X, Y);
        for (int i = 0; i < P; ++i) {
            p.net.region("a").set_output(X.col(i));
            Vec h = p.net.connection("ab").compute(nullptr, nullptr);
            EXPECT_LT((h - Y.col(i)).cwiseAbs().maxCoeff(), 2e-3f) << rep << " pair " << i;
        }
    }
}

TEST(Weights, DecayShrinksOldMemories) {
    Network net(1);
    net.add_region(RegionSpec{"a", 100});
    net.add_region(RegionSpec{"b", 100});
    ConnectionSpec s;
    s.name = "ab";
    s.sources = {"a"};
    s.target = "b";
    s.decay = 0.1;
    net.add_connection(s);
    Rng rng(3);
    Vec x = rng.pattern(100, Activation::Sign, 0, 1), y = rng.pattern(100, Activation::Sign, 0, 1);
    net.region("a").set_output(x);
    net.region("b").set_output(y);
    net.connection("ab").learn(nullptr, nullptr, false, false);
    const float before = net.connection("ab").compute(nullptr, nullptr).dot(y);
    for (int k = 0; k < 5; ++k) {
        net.region("a").set_output(rng.pattern(100, Activation::Sign, 0, 1));
        net.connection("ab").learn(nullptr, nullptr, false, false);
    }
    net.region("a").set_output(x);
    const float after = net.connection("ab").compute(nullptr, nullptr).dot(y);
    EXPECT_LT(after, 0.75f * before);
    EXPECT_GT(after, 0.3f * before);
}
