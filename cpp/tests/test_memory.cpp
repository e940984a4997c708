// Long- and short-term memory (the separated layout), damage and probes.
#include "neuroceril/network.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace nc;

namespace {

ConnectionSpec conn(const std::string& name, const std::string& src, const std::string& tgt, ConnKind kind,
                    Representation rep = Representation::Auto) {
    ConnectionSpec c;
    c.name = name;
    c.sources = {src};
    c.target = tgt;
    c.kind = kind;
    c.representation = rep;
    return c;
}

// An auto connection on a random-code region with K flashed attractors.
struct RandomMemory {
    Network net;
    Mat P;
    RandomMemory(int n, int k, uint64_t seed, Representation rep = Representation::LowRank) : net(seed), P(n, k) {
        net.add_region(RegionSpec{"mem", n});
        net.add_connection(conn("auto", "mem", "mem", ConnKind::Auto, rep));
        for (int i = 0; i < k; ++i) P.col(i) = net.rng().pattern(n, Activation::Sign, 0, 1);
        net.connection("auto").flash(P, P);
    }
    // The pre-activation the weights give pattern x (both stores).
    Vec drive(const Vec& x) {
        net.region("mem").set_output(x);
        return net.connection("auto").compute(nullptr, nullptr);
    }
    void learn(const Vec& x) {
        net.region("mem").set_output(x);
        net.connection("auto").learn(nullptr, nullptr, false, false);
    }
};

}  // namespace

// The paper's limitation, on the store-erase rule: every new memory moves what a
// unified memory gives the program's patterns. Frozen long-term memory does not move,
// whatever short-term memory learns, and each short-term memory is stored exactly
// (hetero connections). An auto connection has no self-connections, and zeroing the
// diagonal of each short-term term leaves it a change of order 1/N per unit and
// update: far below the unified memory's 1/sqrt(N), never exactly zero.
TEST(Separated, ShortTermLearningLeavesLongTermAssociationsWhereTheyWere) {
    const int N = 512, K = 64, M = 24;
    for (Representation rep : {Representation::LowRank, Representation::Dense}) {
        for (ConnKind kind : {ConnKind::Hetero, ConnKind::Auto}) {
            auto make = [&](bool separated) {
                auto m = std::make_unique<RandomMemory>(N, K, 5, rep);
                if (kind == ConnKind::Hetero) {
                    // A hetero connection mem -> mem (self-connections allowed).
                    m->net.add_connection(conn("hetero", "mem", "mem", ConnKind::Hetero, rep));
                    m->net.connection("hetero").flash(m->P, m->P);
                }
                if (separated) m->net.freeze_long_term();
                return m;
            };
            const std::string c = kind == ConnKind::Hetero ? "hetero" : "auto";
            auto unified = make(false), separated = make(true);
            EXPECT_TRUE(separated->net.separated());
            EXPECT_EQ(separated->net.connection(c).long_term_keys(), K);
            auto drive = [&](RandomMemory& m, const Vec& x) {
                m.net.region("mem").set_output(x);
                return Vec(m.net.connection(c).compute(nullptr, nullptr));
            };
            std::vector<Vec> before;
            for (int k = 0; k < K; ++k) before.push_back(drive(*unified, unified->P.col(k)));
            auto drift = [&](RandomMemory& m) {
                float worst = 0.0f;
                for (int k = 0; k < K; ++k) worst = std::max(worst, (drive(m, m.P.col(k)) - before[k]).cwiseAbs().maxCoeff());
                return worst;
            };
            Rng rng(9);
            Vec last;
            for (int i = 0; i < M; ++i) {
                last = rng.pattern(N, Activation::Sign, 0, 1);
                for (RandomMemory* m : {unified.get(), separated.get()}) {
                    m->net.region("mem").set_output(last);
                    m->net.connection(c).learn(nullptr, nullptr, false, false);
                }
            }
            const float du = drift(*unified), ds = drift(*separated);
            EXPECT_GT(du, 0.05f);
            if (kind == ConnKind::Hetero) {
                EXPECT_LT(ds, 1e-3f);
                EXPECT_LT((drive(*separated, last) - last).cwiseAbs().maxCoeff(), 1e-3f);
            } else {
                EXPECT_LT(ds, du / 8);
                EXPECT_LT(ds, 4.0f * M / N);
            }
        }
    }
}

// A source long-term memory already holds (a rebinding) is relearned through its dual
// vector: it maps to the new target, the other long-term keys do not move, and
// clearing short-term memory brings the old target back.
TEST(Separated, RebindingALongTermKeyMovesNoOtherAndClearingRestoresIt) {
    const int N = 256, K = 16;
    Network net(3);
    net.add_region(RegionSpec{"a", N});
    net.add_region(RegionSpec{"b", N});
    net.add_connection(conn("h", "a", "b", ConnKind::Hetero, Representation::LowRank));
    Mat X(N, K), Y(N, K);
    for (int k = 0; k < K; ++k) {
        X.col(k) = net.rng().pattern(N, Activation::Sign, 0, 1);
        Y.col(k) = net.rng().pattern(N, Activation::Sign, 0, 1);
    }
    Connection& h = net.connection("h");
    h.flash(X, Y);
    net.freeze_long_term();
    const Vec t = net.rng().pattern(N, Activation::Sign, 0, 1);
    net.region("a").set_output(X.col(3));
    net.region("b").set_output(t);
    h.learn(nullptr, nullptr, false, false);
    auto out = [&](const Vec& x) {
        net.region("a").set_output(x);
        return h.compute(nullptr, nullptr);
    };
    EXPECT_LT((out(X.col(3)) - t).cwiseAbs().maxCoeff(), 1e-3f);
    for (int k = 0; k < K; ++k)
        if (k != 3) EXPECT_LT((out(X.col(k)) - Y.col(k)).cwiseAbs().maxCoeff(), 1e-3f) << k;
    net.clear_short_term();
    EXPECT_LT((out(X.col(3)) - Y.col(3)).cwiseAbs().maxCoeff(), 1e-3f);
    EXPECT_THROW(h.flash(X, Y), ValueError);  // long-term memory is built before freezing
}

// On orthogonal codes: the same, on coefficients; new memories take fresh rows, and
// once short-term memory is cleared the rows they took are handed out again, in order,
// while named symbols keep theirs.
TEST(Separated, SpectralStoresAndCodeBooksForgetTheRunOnly) {
    Network net(11);
    RegionSpec a{"a", 256};
    a.code = CodeKind::Orthogonal;
    a.blocks = 2;
    a.space = "A";
    net.add_region(a);
    net.add_connection(conn("auto", "a", "a", ConnKind::Auto));
    Region& r = net.region("a");
    Codebook& cb = r.codebook();
    std::vector<std::string> names;
    for (int k = 0; k < 20; ++k) names.push_back("p" + std::to_string(k));
    for (const auto& s : names) cb.add(s, net.rng());
    Connection& c = net.connection("auto");
    std::vector<Spec> X;
    for (const auto& s : names) X.push_back(cb.spec(cb.index(s)));
    c.flash_spec(X, X);
    net.freeze_long_term();
    const int free0 = cb.free_patterns();
    std::vector<Spec> first;
    for (int i = 0; i < 5; ++i) {
        first.push_back(cb.fresh_spec());
        r.set_output_spec(first.back());
        c.learn(nullptr, nullptr, false, false);
    }
    cb.add("named", net.rng());  // a symbol made after freezing keeps its pattern
    EXPECT_EQ(cb.free_patterns(), free0 - 6);
    EXPECT_EQ(c.rank(), 25);
    for (const Spec& x : X) {
        r.set_output_spec(x);
        EXPECT_EQ(r.activate_spec(c.compute_spec(nullptr)), x);
    }
    net.clear_short_term();
    EXPECT_EQ(c.rank(), 20);
    EXPECT_EQ(cb.free_patterns(), free0 - 1);
    for (int i = 0; i < 5; ++i) EXPECT_EQ(cb.fresh_spec(), first[i]) << i;
    EXPECT_NE(cb.fresh_spec(), cb.spec(cb.index("named")));
}

// The emulator forgets the same associations: its tables return to what was flashed.
TEST(Separated, SymbolicTablesForgetTheRun) {
    Network net(1, /*symbolic=*/true);
    net.add_region(RegionSpec{"a", 64});
    net.add_region(RegionSpec{"b", 64});
    net.add_connection(conn("h", "a", "b", ConnKind::Hetero));
    for (const char* s : {"x", "y"}) net.region("a").codebook().add(s, net.rng());
    for (const char* s : {"u", "v"}) net.region("b").codebook().add(s, net.rng());
    Connection& h = net.connection("h");
    h.sym_flash({{0}}, {0}, {});
    net.freeze_long_term();
    net.region("a").set_state_id(0);
    net.region("b").set_state_id(1);
    h.sym_learn(-1, false, false);
    net.region("a").set_state_id(1);
    net.region("b").set_state_id(0);
    h.sym_learn(-1, false, false);
    net.region("a").set_state_id(0);
    EXPECT_EQ(h.sym_compute(-1, false), 1);
    net.clear_short_term();
    EXPECT_EQ(h.sym_compute(-1, false), 0);
    net.region("a").set_state_id(1);
    EXPECT_EQ(h.sym_compute(-1, false), kJunk);
    Network unified(1, true);
    EXPECT_THROW(unified.clear_short_term(), Error);
}

// A lesion computes the product with the removed synapses zeroed, on every route, and
// removes about the fraction asked for.
TEST(Lesion, EveryRouteEqualsTheMaskedDenseProduct) {
    const int N = 256, K = 24;
    RandomMemory low(N, K, 4, Representation::LowRank), dense(N, K, 4, Representation::Dense);
    Network sp(4);
    RegionSpec a{"a", N};
    a.code = CodeKind::Orthogonal;
    a.blocks = 2;
    a.space = "A";
    sp.add_region(a);
    sp.add_connection(conn("auto", "a", "a", ConnKind::Auto));
    std::vector<Spec> X;
    for (int k = 0; k < K; ++k) X.push_back(sp.region("a").codebook().spec(sp.region("a").codebook().add("p" + std::to_string(k), sp.rng())));
    sp.connection("auto").flash_spec(X, X);
    Rng rng(2);
    for (Network* net : {&low.net, &dense.net, &sp}) {
        Connection& c = net->connection("auto");
        const Mat W = c.weight_matrix();
        c.set_lesion(0.25, 17, 16);
        const Lesion& l = c.lesion();
        ASSERT_TRUE(l.active());
        Mat M(N, N);
        for (int i = 0; i < N; ++i) M.row(i) = l.keep_units[l.target_colour[i]].transpose();
        EXPECT_NEAR(1.0 - M.mean(), 0.25, 0.03);
        const Mat Wl = W.cwiseProduct(M);
        for (int t = 0; t < 4; ++t) {
            const Vec x = rng.pattern(N, Activation::Sign, 0, 1);
            net->region(c.sources()[0]->name()).set_output(x);
            const Vec y = c.compute(nullptr, nullptr);
            EXPECT_LT((y - Wl * x).cwiseAbs().maxCoeff(), 1e-3f);
        }
        c.set_lesion(0.0, 17, 16);
        net->region(c.sources()[0]->name()).set_output(low.P.col(0));
        EXPECT_LT((c.compute(nullptr, nullptr) - W * low.P.col(0)).cwiseAbs().maxCoeff(), 1e-3f);
    }
}

// Unit noise flips about rate x units per step, from its own seed, and only where asked.
TEST(UnitNoise, FlipsTheExpectedShareOfUnitsReproducibly) {
    auto run = [](double rate, uint64_t seed) {
        Network net(0);
        net.add_region(RegionSpec{"a", 4096});
        net.add_region(RegionSpec{"b", 64});
        net.set_unit_noise({"a"}, rate, seed);
        const Vec b0 = net.region("b").output();
        for (int t = 0; t < 50; ++t) net.step(nullptr);
        EXPECT_EQ(net.region("b").output(), b0);
        return std::make_pair(net.unit_flips(), Vec(net.region("a").output()));
    };
    const auto [flips, state] = run(0.01, 7);
    EXPECT_NEAR(static_cast<double>(flips), 0.01 * 4096 * 50, 5 * std::sqrt(0.01 * 4096 * 50));
    EXPECT_EQ(run(0.01, 7).second, state);
    EXPECT_NE(run(0.01, 8).second, state);
    EXPECT_EQ(run(0.0, 7).first, 0);
    Network net(0);
    net.add_region(RegionSpec{"m", 16, Activation::Heaviside});
    EXPECT_THROW(net.set_unit_noise({"m"}, 0.1, 1), ValueError);
    EXPECT_THROW(net.set_unit_noise({"nope"}, 0.1, 1), UnknownName);
}

// The probe recalls flashed attractors from 10%-flipped cues, changes nothing, and reads
// long-term memory alone when asked; junk cues (half the units flipped) fail.
TEST(RecallProbe, RecallsFlashedAttractorsAndOnlyReads) {
    const int N = 1024, K = 32;
    RandomMemory m(N, K, 6);
    for (int k = 0; k < K; ++k) m.net.region("mem").codebook().add("p" + std::to_string(k), m.P.col(k));
    std::vector<int> all(K);
    for (int k = 0; k < K; ++k) all[k] = k;
    Connection& c = m.net.connection("auto");
    const Vec state = m.net.region("mem").output();
    const auto stats = c.stats();
    const auto ok = c.recall_probe(all, 0.1, 3, 50);
    EXPECT_EQ(std::count(ok.begin(), ok.end(), 1), K);
    EXPECT_EQ(m.net.region("mem").output(), state);
    EXPECT_EQ(c.stats().activations, stats.activations);
    const auto bad = c.recall_probe(all, 0.5, 3, 50);
    EXPECT_LT(std::count(bad.begin(), bad.end(), 1), K / 4);
    m.net.freeze_long_term();
    const auto lt = c.recall_probe(all, 0.1, 3, 50, true);
    EXPECT_EQ(lt, ok);
    EXPECT_THROW(c.recall_probe(all, 1.5, 3, 50), ValueError);
}
