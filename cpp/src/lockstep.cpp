#include "neuroceril/lockstep.hpp"

#include <algorithm>

namespace nc {

Lockstep::Lockstep(Network& neural, Network& emulated, std::vector<std::string> skip, float sure, float threshold)
    : neural_(neural), emul_(emulated), sure_(sure), threshold_(threshold) {
    if (neural.symbolic() || !emulated.symbolic())
        throw ValueError("check mode needs a neural network and a symbolic one, in that order");
    if (neural.num_regions() != emulated.num_regions() || neural.num_gates() != emulated.num_gates())
        throw ValueError("check mode needs two networks built from one description");
    for (int i = 0; i < neural.num_regions(); ++i) {
        if (neural.region(i).name() != emulated.region(i).name())
            throw ValueError("check mode: region " + std::to_string(i) + " is '" + neural.region(i).name() +
                             "' in one network and '" + emulated.region(i).name() + "' in the other");
        if (std::find(skip.begin(), skip.end(), neural.region(i).name()) == skip.end()) compared_.push_back(i);
    }
}

void Lockstep::feed(const std::vector<std::string>& inputs) {
    neural_.feed(inputs);
    emul_.feed(inputs);
}

void Lockstep::name_fresh_memories(const std::vector<int>& gates) {
    for (int g : gates) {
        const Gate& gate = emul_.gate(g);
        if (gate.kind != GateKind::Noise) continue;
        const Region& e = emul_.region(gate.region);
        Region& n = neural_.region(gate.region);
        const std::string name = e.id_name(e.state_id());
        if (n.spectral()) n.codebook().add(name, n.output_spec());
        else n.codebook().add(name, n.output());
    }
}

void Lockstep::compare_regions() {
    for (int i : compared_) {
        const Region& e = emul_.region(i);
        if (e.state_id() == kJunk) continue;  // "don't care": see the class comment
        const std::string want = e.id_name(e.state_id());
        const Region& n = neural_.region(i);
        const Codebook& cb = n.codebook();
        if (cb.contains(want)) {
            const int k = cb.index(want);
            const float sim = n.spectral() ? cb.similarity(k, n.output_spec()) : cb.similarity(k, n.output());
            if (sim >= sure_) continue;
        }
        const auto [k, sim] = n.spectral() ? cb.decode(n.output_spec()) : cb.decode(n.output());
        const std::string got = (k >= 0 && sim >= threshold_) ? cb.symbol(k) : "?";
        if (got != want) {
            mismatch_ = Mismatch{steps_, n.name(), got, want, sim};
            return;
        }
    }
}

namespace {

std::string gate_names(const Network& net, const std::vector<int>& gates) {
    std::string s;
    for (int g : gates) s += (s.empty() ? "" : ",") + net.gate(g).spec.name;
    return s;
}

}  // namespace

LockstepResult Lockstep::run(long long max_steps) {
    LockstepResult res;
    long long budget = max_steps;
    while (budget > 0 && !mismatch_) {
        std::vector<int> ge = emul_.controller_gates();
        std::vector<int> gn = neural_.controller_gates();
        std::sort(ge.begin(), ge.end());
        std::sort(gn.begin(), gn.end());
        if (ge != gn) {
            mismatch_ = Mismatch{steps_, "gates", gate_names(neural_, gn), gate_names(emul_, ge), 0.0f};
            break;
        }
        bool reads = false;
        for (int g : ge) reads = reads || emul_.gate(g).kind == GateKind::Read;
        if (reads && emul_.pending_inputs() == 0) {
            res.reason = StopReason::InputExhausted;
            break;
        }
        const bool halted_e = emul_.step(&ge);
        const bool halted_n = neural_.step(&gn);
        ++steps_;
        ++res.steps;
        --budget;
        name_fresh_memories(ge);
        compare_regions();
        std::vector<Output> oe = emul_.take_printed(), on = neural_.take_printed();
        bool same = oe.size() == on.size();
        for (std::size_t k = 0; same && k < oe.size(); ++k) same = oe[k].symbol == on[k].symbol;
        if (!mismatch_ && !same) {
            std::string a, b;
            for (const Output& o : on) a += (a.empty() ? "" : " ") + o.symbol;
            for (const Output& o : oe) b += (b.empty() ? "" : " ") + o.symbol;
            mismatch_ = Mismatch{steps_, "output", a, b, 0.0f};
        }
        res.outputs.insert(res.outputs.end(), oe.begin(), oe.end());
        if (halted_e || halted_n) {
            res.reason = StopReason::Halted;
            break;
        }
    }
    res.mismatch = mismatch_;
    return res;
}

std::vector<std::pair<std::string, double>> state_difference(Network& a, Network& b) {
    if (a.num_regions() != b.num_regions())
        throw ShapeError("state_difference: the networks have " + std::to_string(a.num_regions()) + " and " +
                         std::to_string(b.num_regions()) + " regions");
    std::vector<std::pair<std::string, double>> out;
    out.reserve(static_cast<std::size_t>(a.num_regions()));
    for (int i = 0; i < a.num_regions(); ++i) {
        const Region& ra = a.region(i);
        const Region& rb = b.region(i);
        if (ra.name() != rb.name() || ra.size() != rb.size())
            throw ShapeError("state_difference: region " + std::to_string(i) + " is '" + ra.name() + "' (" +
                             std::to_string(ra.size()) + " units) in one network and '" + rb.name() + "' (" +
                             std::to_string(rb.size()) + ") in the other");
        double d = 0.0;
        if (ra.spectral() && rb.spectral() && ra.output_spec() == rb.output_spec()) {
            d = 0.0;
        } else {
            d = static_cast<double>((ra.output() - rb.output()).cwiseAbs().maxCoeff());
        }
        out.emplace_back(ra.name(), d);
    }
    return out;
}

}  // namespace nc
