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

namespace {

// Lesion tests: an auto connection on low-rank and dense random memories, and on an
// orthogonal-code region (spectral), with a spectral hetero connection from that region
// into a second orthogonal region and one into a random-code (dense-coordinate) region.
struct LesionNets {
    static constexpr int N = 256, K = 24;
    RandomMemory low{N, K, 4, Representation::LowRank}, dense{N, K, 4, Representation::Dense};
    Network sp{4};
    LesionNets() {
        RegionSpec a{"a", N};
        a.code = CodeKind::Orthogonal;
        a.blocks = 2;
        a.space = "A";
        sp.add_region(a);
        RegionSpec b{"b", N / 2};
        b.code = CodeKind::Orthogonal;
        b.blocks = 4;
        b.space = "B";
        sp.add_region(b);
        sp.add_region(RegionSpec{"d", 96});
        sp.add_connection(conn("auto", "a", "a", ConnKind::Auto));
        sp.add_connection(conn("ab", "a", "b", ConnKind::Hetero));
        sp.add_connection(conn("ad", "a", "d", ConnKind::Hetero));
        std::vector<Spec> X, Y;
        Mat Xu(N, K), Du(96, K);
        for (int k = 0; k < K; ++k) {
            Codebook& cb = sp.region("a").codebook();
            X.push_back(cb.spec(cb.add("p" + std::to_string(k), sp.rng())));
            Codebook& cbb = sp.region("b").codebook();
            Y.push_back(cbb.spec(cbb.add("q" + std::to_string(k), sp.rng())));
            Xu.col(k) = sp.region("a").basis()->synthesise(X.back());
            Du.col(k) = sp.rng().pattern(96, Activation::Sign, 0, 1);
        }
        sp.connection("auto").flash_spec(X, X);
        sp.connection("ab").flash_spec(X, Y);
        sp.connection("ad").flash(Xu, Du);
    }
    std::vector<Connection*> connections() {
        return {&low.net.connection("auto"), &dense.net.connection("auto"), &sp.connection("auto"),
                &sp.connection("ab"), &sp.connection("ad")};
    }
};

// The lesion's synapse mask (1: kept), from its own rule, without the diagonal an auto
// connection lacks.
Mat kept(const Connection& c) {
    const Lesion& l = c.lesion();
    const int rows = c.target().size(), cols = c.source_size();
    Mat M(rows, cols);
    for (int i = 0; i < rows; ++i)
        for (int j = 0; j < cols; ++j) M(i, j) = l.removes(i, j) ? 0.0f : 1.0f;
    return M;
}

}  // namespace

// A lesion computes the product with the removed synapses zeroed, on every route: the
// dense and low-rank weights and the spectral ones (into a spectral or a dense-coordinate
// target, with and without a zero diagonal). The spectral route computes few
// coefficients directly and many by block transforms: a quarter in 16 classes takes
// the first way, 60% in one class the second, 5% in 4 classes a mix.
TEST(Lesion, EveryRouteEqualsTheMaskedDenseProduct) {
    LesionNets nets;
    Rng rng(2);
    for (Connection* cp : nets.connections()) {
      for (const auto& [fraction, classes] : std::vector<std::pair<double, int>>{{0.25, 16}, {0.6, 1}, {0.05, 4}}) {
        Connection& c = *cp;
        SCOPED_TRACE(c.name() + (c.spectral() ? " (spectral) " : " (dense or low-rank) ") + std::to_string(fraction));
        Region& src = *c.sources()[0];
        const Mat W = c.weight_matrix();
        const float tol = 1e-4f * std::max(1.0f, W.cwiseAbs().maxCoeff() * static_cast<float>(src.size()));
        c.set_lesion(fraction, 17, classes);
        ASSERT_TRUE(c.lesion().active());
        const Mat Wl = W.cwiseProduct(kept(c));
        for (int t = 0; t < 4; ++t) {
            // Random states and the code patterns themselves (sparse coefficients).
            Vec x = rng.pattern(src.size(), Activation::Sign, 0, 1);
            if (t % 2 && c.spectral()) x = src.basis()->synthesise(src.codebook().spec(t));
            src.set_output(x);
            const Vec y = c.compute(nullptr, nullptr);
            EXPECT_LT((y - Wl * x).cwiseAbs().maxCoeff(), tol);
            EXPECT_GT((W * x - Wl * x).cwiseAbs().maxCoeff(), 10 * tol);  // the lesion changed something
        }
        c.set_lesion(0.0, 17, 16);
        EXPECT_FALSE(c.lesion().active());
        const Vec x = rng.pattern(src.size(), Activation::Sign, 0, 1);
        src.set_output(x);
        EXPECT_LT((c.compute(nullptr, nullptr) - W * x).cwiseAbs().maxCoeff(), tol);
      }
    }
}

// Learning through a lesion: the store-erase error t - W x of a lesioned product has
// every coefficient, so the terms learned after it have dense targets, which the
// lesioned spectral product takes by units (its other terms by coefficients). Both, with
// the sparse overlap of the source and the zero diagonal, equal the masked dense product
// of the learned weights, on code patterns (few coefficients: the cut spectra) and
// random states (many: a transform per class).
TEST(Lesion, LearningThroughItEqualsTheMaskedDenseProduct) {
    LesionNets nets;
    Rng rng(5);
    for (Connection* cp : {&nets.sp.connection("auto"), &nets.sp.connection("ab")}) {
        Connection& c = *cp;
        SCOPED_TRACE(c.name());
        Region& src = *c.sources()[0];
        Region& tgt = c.target();
        c.set_lesion(0.05, 23, 16);
        const int before = c.rank();
        for (int k = 0; k < 6; ++k) {
            Codebook& cb = src.codebook();
            const int p = cb.add("new" + std::to_string(k) + c.name(), nets.sp.rng());
            src.set_output(src.basis()->synthesise(cb.spec(p)));
            if (&tgt != &src) tgt.set_output(tgt.basis()->synthesise(tgt.codebook().spec(k)));
            c.learn(nullptr, nullptr, false, false);
        }
        ASSERT_GT(c.rank(), before);
        const Mat W = c.weight_matrix();
        const float tol = 1e-4f * std::max(1.0f, W.cwiseAbs().maxCoeff() * static_cast<float>(src.size()));
        const Mat Wl = W.cwiseProduct(kept(c));
        for (int t = 0; t < 6; ++t) {
            Vec x = rng.pattern(src.size(), Activation::Sign, 0, 1);
            if (t % 2) x = src.basis()->synthesise(src.codebook().spec(t));
            src.set_output(x);
            const Vec y = c.compute(nullptr, nullptr);
            EXPECT_LT((y - Wl * x).cwiseAbs().maxCoeff(), tol);
            EXPECT_GT((W * x - Wl * x).cwiseAbs().maxCoeff(), 10 * tol);
        }
    }
}

// The lesioned product keeps dense targets' units by term; forgetting short-term memory
// puts other terms at those places, which it must not take for the old ones.
TEST(Lesion, ClearingShortTermMemoryForgetsWhatTheLesionedProductKept) {
    LesionNets nets;
    Connection& c = nets.sp.connection("auto");
    Region& r = c.target();
    Codebook& cb = r.codebook();
    c.freeze_long_term();
    c.set_lesion(0.05, 29, 16);
    auto learn_new = [&](const std::string& tag) {
        for (int k = 0; k < 3; ++k) {
            r.set_output(r.basis()->synthesise(cb.spec(cb.add(tag + std::to_string(k), nets.sp.rng()))));
            c.learn(nullptr, nullptr, false, false);
        }
    };
    const Vec probe = r.basis()->synthesise(cb.spec(1));
    learn_new("first");
    r.set_output(probe);
    c.compute(nullptr, nullptr);  // the first terms' units are kept
    c.clear_short_term();
    learn_new("second");
    const Mat Wl = c.weight_matrix().cwiseProduct(kept(c));
    const float tol = 1e-4f * std::max(1.0f, Wl.cwiseAbs().maxCoeff() * static_cast<float>(r.size()));
    r.set_output(probe);
    EXPECT_LT((c.compute(nullptr, nullptr) - Wl * probe).cwiseAbs().maxCoeff(), tol);
}

// Issue 39: a lesion removes the fraction asked, to within one synapse per target unit
// (1 / source units), on every route, down to 0.5%: each target unit loses exactly
// round(fraction x source units) synapses (one fewer where an auto connection's own
// unit is chosen: that synapse does not exist), and fraction() is the count of the
// mask's removed synapses over those that exist. (Before, 0.5% to 3% removed nothing
// and 5% removed 6.25%.) A fraction that rounds to no synapse is refused.
TEST(Lesion, RemovesTheFractionAskedToWithinOneSynapsePerUnit) {
    LesionNets nets;
    for (Connection* cp : nets.connections()) {
        Connection& c = *cp;
        SCOPED_TRACE(c.name());
        const int rows = c.target().size(), cols = c.source_size();
        const bool self = c.kind() == ConnKind::Auto;
        for (double f : {0.005, 0.01, 0.02, 0.03, 0.05, 0.3}) {
            SCOPED_TRACE(f);
            c.set_lesion(f, 7, 16);
            const Lesion& l = c.lesion();
            ASSERT_TRUE(l.active());
            const Mat M = kept(c);
            const int r = static_cast<int>(std::lround(f * cols));
            long long removed = 0;
            for (int i = 0; i < rows; ++i) {
                const int lost = static_cast<int>(cols - M.row(i).sum());
                const bool own = self && l.removes(i, i);
                EXPECT_EQ(lost - (own ? 1 : 0), r - (own ? 1 : 0));
                removed += lost - (own ? 1 : 0);
            }
            const long long synapses = static_cast<long long>(rows) * (cols - (self ? 1 : 0));
            EXPECT_EQ(l.removed, removed);
            EXPECT_EQ(l.synapses, synapses);
            EXPECT_DOUBLE_EQ(l.fraction(), static_cast<double>(removed) / static_cast<double>(synapses));
            EXPECT_LE(std::abs(l.fraction() - f), 1.0 / cols);
        }
        // Another seed, another choice; the same seed, the same one.
        c.set_lesion(0.05, 7, 16);
        const Mat a = kept(c);
        c.set_lesion(0.05, 8, 16);
        EXPECT_NE(kept(c), a);
        c.set_lesion(0.05, 7, 16);
        EXPECT_EQ(kept(c), a);
        // Less than half a synapse per target unit cannot be lesioned: refused, not dropped.
        EXPECT_THROW(c.set_lesion(0.4 / cols, 7, 16), ValueError);
        EXPECT_THROW(c.set_lesion(1.5, 7, 16), ValueError);
        EXPECT_THROW(c.set_lesion(0.1, 7, 0), ValueError);
        c.set_lesion(0.0, 7, 16);
        EXPECT_EQ(c.lesion().fraction(), 0.0);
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
