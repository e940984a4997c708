// Python bindings: the engine as the module `neuroceril_cpp`.
//
// Names of activations, kinds, rules and representations are plain strings so that
// Python code reads like a model description; bad names raise ValueError listing the
// valid ones. Region states are returned as numpy views of the engine's storage.
#include "neuroceril/lockstep.hpp"
#include "neuroceril/network.hpp"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <map>

namespace py = pybind11;
using namespace nc;

namespace {

template <class E>
E parse_enum(const std::string& what, const std::string& name, const std::map<std::string, E>& table) {
    auto it = table.find(name);
    if (it != table.end()) return it->second;
    std::string valid;
    for (const auto& kv : table) valid += (valid.empty() ? "" : ", ") + kv.first;
    throw ValueError("unknown " + what + " '" + name + "'; expected one of: " + valid);
}

template <class E>
std::string enum_name(E value, const std::map<std::string, E>& table) {
    for (const auto& kv : table)
        if (kv.second == value) return kv.first;
    return "?";
}

const std::map<std::string, Activation> kActivations = {
    {"sign", Activation::Sign}, {"heaviside", Activation::Heaviside}, {"tanh", Activation::Tanh}};
const std::map<std::string, CodeKind> kCodes = {
    {"random", CodeKind::Random}, {"hadamard", CodeKind::Hadamard}, {"orthogonal", CodeKind::Orthogonal}};
const std::map<std::string, ConnKind> kKinds = {
    {"hetero", ConnKind::Hetero}, {"auto", ConnKind::Auto}, {"compare", ConnKind::Compare}, {"copy", ConnKind::Copy}};
const std::map<std::string, Rule> kRules = {{"store_erase", Rule::StoreErase}, {"hebbian", Rule::Hebbian}};
const std::map<std::string, Representation> kReps = {
    {"dense", Representation::Dense}, {"lowrank", Representation::LowRank}, {"auto", Representation::Auto},
    {"spectral", Representation::Spectral}};
const std::map<std::string, GateKind> kGates = {
    {"learn", GateKind::Learn},   {"stash", GateKind::Stash},       {"activate", GateKind::Activate},
    {"noise", GateKind::Noise},   {"bias", GateKind::Bias},         {"read", GateKind::Read},
    {"converge", GateKind::Converge}, {"print", GateKind::Print},   {"halt", GateKind::Halt}};
const std::map<std::string, StopReason> kReasons = {
    {"halted", StopReason::Halted}, {"max_steps", StopReason::MaxSteps},
    {"input_exhausted", StopReason::InputExhausted}};

using FArray = py::array_t<float, py::array::c_style | py::array::forcecast>;

// A 1-D float32 array from Python, checked for shape; values are copied into a Vec.
Vec to_vec(const FArray& a, Eigen::Index n, const std::string& what) {
    if (a.ndim() != 1) throw ShapeError(what + " must be a 1-D array, got " + std::to_string(a.ndim()) + " dimensions");
    check_size(a.shape(0), n, what);
    Vec v = Eigen::Map<const Vec>(a.data(), a.shape(0));
    check_finite(v, what);
    return v;
}

// Rows of a 2-D array as the columns of a matrix (patterns are rows in numpy).
Mat rows_to_cols(const FArray& a, Eigen::Index n, const std::string& what) {
    if (a.ndim() != 2) throw ShapeError(what + " must be a 2-D array (patterns x units)");
    check_size(a.shape(1), n, what + " (units per pattern)");
    using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    Eigen::Map<const RowMat> m(a.data(), a.shape(0), a.shape(1));
    return m.transpose();
}

py::array view(const Vec& v, py::handle owner, bool writable) {
    py::array a(py::dtype::of<float>(), {v.size()}, {static_cast<py::ssize_t>(sizeof(float))}, v.data(), owner);
    if (!writable) py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
    return a;
}

py::array to_numpy(const Vec& v) {
    py::array_t<float> a(v.size());
    std::copy(v.data(), v.data() + v.size(), a.mutable_data());
    return std::move(a);
}

py::array to_numpy(const Mat& m) {
    py::array_t<float> a({m.rows(), m.cols()});
    auto r = a.mutable_unchecked<2>();
    for (Eigen::Index i = 0; i < m.rows(); ++i)
        for (Eigen::Index j = 0; j < m.cols(); ++j) r(i, j) = m(i, j);
    return std::move(a);
}

// Masks given by name of a context region; "" or None means no mask.
struct Masks {
    Mask s, t;
    Mask* src = nullptr;
    Mask* tgt = nullptr;
    Masks(Network& net, const std::optional<std::string>& src_ctx, const std::optional<std::string>& tgt_ctx) {
        if (src_ctx && !src_ctx->empty()) {
            s = net.mask_of(net.region_index(*src_ctx));
            src = &s;
        }
        if (tgt_ctx && !tgt_ctx->empty()) {
            t = net.mask_of(net.region_index(*tgt_ctx));
            tgt = &t;
        }
    }
};

std::string representation(const Connection& c) {
    if (c.kind() == ConnKind::Compare) return "compare";
    if (c.kind() == ConnKind::Copy) return "copy";
    if (c.spectral()) return "spectral";
    return c.weights().is_dense() ? "dense" : "lowrank";
}

py::dict connection_stats(const Connection& c) {
    py::dict d;
    d["activations"] = c.stats().activations;
    d["learnings"] = c.stats().learnings;
    d["patterns"] = c.stats().patterns;
    if (c.has_weights()) {
        d["rank"] = c.rank();
        d["bytes"] = c.bytes();
        d["representation"] = representation(c);
    }
    return d;
}

std::vector<int> gate_ids(Network& net, const py::iterable& gates) {
    std::vector<int> ids;
    for (py::handle h : gates) {
        if (py::isinstance<py::str>(h)) {
            ids.push_back(net.gate_index(h.cast<std::string>()));
        } else {
            const int i = h.cast<int>();
            if (i < 0 || i >= net.num_gates()) throw UnknownName("no gate with index " + std::to_string(i));
            ids.push_back(i);
        }
    }
    return ids;
}

py::list outputs_list(const std::vector<Output>& outs) {
    py::list l;
    for (const auto& o : outs) l.append(py::make_tuple(o.t, o.symbol, o.similarity));
    return l;
}

}  // namespace

PYBIND11_MODULE(neuroceril_cpp, m) {
    m.doc() = "NeuroCERIL's attractor-network engine: regions, gated connections, one-step learning.";

    // Base first: pybind11 tries the most recently registered translator first.
    static py::exception<Error> engine_error(m, "EngineError", PyExc_RuntimeError);
    static py::exception<UnknownName> unknown(m, "UnknownNameError", PyExc_KeyError);
    static py::exception<ShapeError> shape(m, "ShapeError", PyExc_ValueError);
    static py::exception<nc::ValueError> value(m, "EngineValueError", PyExc_ValueError);
    static py::exception<SelfCheckError> selfcheck(m, "SelfCheckError", engine_error.ptr());
    static py::exception<CapacityError> capacity(m, "CapacityError", selfcheck.ptr());
    py::register_exception_translator([](std::exception_ptr p) {
        try {
            if (p) std::rethrow_exception(p);
        } catch (const SelfCheckError& e) {
            // The exception carries where it happened: .timestep and .region.
            const bool cap = dynamic_cast<const CapacityError*>(&e) != nullptr;
            py::object type = cap ? py::object(capacity) : py::object(selfcheck);
            py::object inst = type(e.what());
            inst.attr("timestep") = e.timestep;
            inst.attr("region") = e.region;
            PyErr_SetObject(type.ptr(), inst.ptr());
        } catch (const UnknownName& e) {
            py::set_error(unknown, e.what());
        } catch (const ShapeError& e) {
            py::set_error(shape, e.what());
        } catch (const nc::ValueError& e) {
            py::set_error(value, e.what());
        } catch (const Error& e) {
            py::set_error(engine_error, e.what());
        }
    });

    m.def("bytes_read", []() { return Traffic::bytes(); },
          "Bytes the engine's kernels have read from weights, code books and states in this thread "
          "(an account kept by the kernels, not a hardware counter).");
    m.def("reset_bytes_read", []() { Traffic::bytes() = 0; });

    py::class_<Region>(m, "Region", "A population of units with a code book; owned by its Network.")
        .def_property_readonly("name", &Region::name)
        .def_property_readonly("size", &Region::size)
        .def_property_readonly("activation", [](const Region& r) { return enum_name(r.activation(), kActivations); })
        .def_property_readonly("input", [](py::object self) { return view(self.cast<Region&>().input(), self, false); },
                               "Read-only view of the input accumulated for the next cycle; add to it with drive().")
        .def_property_readonly("output", [](py::object self) { return view(self.cast<Region&>().output(), self, false); },
                               "Read-only view of the current state; use set_output to change it.")
        .def_property_readonly("stash", [](py::object self) { return view(self.cast<Region&>().stash(), self, false); })
        .def("set_output", [](Region& r, const FArray& a) { r.set_output(to_vec(a, r.size(), "output of '" + r.name() + "'")); })
        .def("set_stash", [](Region& r, const FArray& a) { r.set_stash(to_vec(a, r.size(), "stash of '" + r.name() + "'")); })
        .def("drive", [](Region& r, const FArray& a) { r.drive(to_vec(a, r.size(), "input to '" + r.name() + "'")); },
             "Adds to the input of every unit (they take f(input) at the next cycle).")
        .def("cycle", &Region::cycle, "Moves input through the activation into the output.")
        .def("encode", [](const Region& r, const std::string& s) { return to_numpy(Vec(r.codebook().pattern(s))); })
        .def("decode", [](const Region& r, const FArray& a) {
                 auto [i, sim] = r.codebook().decode(to_vec(a, r.size(), "state to decode"));
                 return py::make_tuple(i >= 0 ? py::object(py::str(r.codebook().symbol(i))) : py::object(py::none()), sim);
             }, "Nearest symbol and its cosine similarity (None, 0.0) for an empty code book.")
        .def("decode_output", [](const Region& r) {
                 auto [i, sim] = r.spectral() ? r.codebook().decode(r.output_spec()) : r.codebook().decode(r.output());
                 return py::make_tuple(i >= 0 ? py::object(py::str(r.codebook().symbol(i))) : py::object(py::none()), sim);
             })
        .def("similarity", [](const Region& r, const std::string& s) {
                 const int i = r.codebook().index(s);
                 return r.spectral() ? r.codebook().similarity(i, r.output_spec()) : r.codebook().similarity(i, r.output());
             }, "Cosine similarity of the output with a symbol's pattern (neural mode).")
        .def("set_symbol", [](Region& r, const std::string& s) {
                 const int i = r.codebook().index(s);
                 if (r.codebook().names_only()) r.set_state_id(i);
                 else if (r.spectral()) r.set_output_spec(r.codebook().spec(i));
                 else r.set_output(r.codebook().pattern(i));
             }, "Puts the region in the state of a code book symbol (either mode).")
        .def("set_stash_symbol", [](Region& r, const std::string& s) {
                 const int i = r.codebook().index(s);
                 if (r.codebook().names_only()) r.set_stash_id(i);
                 else if (r.spectral()) r.set_stash_spec(r.codebook().spec(i));
                 else r.set_stash(r.codebook().pattern(i));
             })
        .def_property_readonly("symbol", [](const Region& r) -> std::string {
                 if (r.codebook().names_only()) return r.id_name(r.state_id());
                 auto [i, sim] = r.spectral() ? r.codebook().decode(r.output_spec()) : r.codebook().decode(r.output());
                 return i >= 0 ? r.codebook().symbol(i) : "?";
             }, "The current state as a symbol: the id's name (symbolic) or the nearest symbol (neural).")
        .def_property_readonly("spectral", &Region::spectral,
                               "Whether the region holds its states as code coefficients (Hadamard or orthogonal code).")
        .def_property_readonly("space", [](const Region& r) { return r.codebook().space(); })
        .def_property_readonly("free_patterns", [](const Region& r) { return r.codebook().free_patterns(); },
                               "Orthogonal patterns its space can still hand out (-1: no limit).")
        .def_property_readonly("coefficients", [](const Region& r) {
                 const Spec& sp = r.output_spec();
                 return py::make_tuple(sp.idx, sp.val);
             }, "The output as (indices, values) of its code coefficients (spectral regions).")
        .def_property_readonly("state_id", &Region::state_id, "Symbolic mode: the state's id.")
        .def("has_symbol", [](const Region& r, const std::string& s) { return r.codebook().contains(s); })
        .def_property_readonly("symbols", [](const Region& r) { return r.codebook().symbols(); });

    py::class_<Connection>(m, "Connection", "A learned pathway between regions; owned by its Network.")
        .def_property_readonly("name", &Connection::name)
        .def_property_readonly("kind", [](const Connection& c) { return enum_name(c.kind(), kKinds); })
        .def_property_readonly("target", [](const Connection& c) { return c.target().name(); })
        .def_property_readonly("sources", [](const Connection& c) {
            std::vector<std::string> s;
            for (auto* r : c.sources()) s.push_back(r->name());
            return s;
        })
        .def_property_readonly("representation", &representation)
        .def_property_readonly("rank", &Connection::rank)
        .def_property_readonly("bytes", &Connection::bytes)
        .def_property_readonly("stats", &connection_stats)
        .def("weights", [](const Connection& c) {
                 if (c.kind() == ConnKind::Compare || c.kind() == ConnKind::Copy)
                     throw ValueError("connection '" + c.name() + "' has no learned weight matrix");
                 return to_numpy(c.weight_matrix());
             }, "The full weight matrix (target x source), materialised: for tests and small regions.")
        .def("densify", [](Connection& c) {
                 if (c.spectral() && c.has_weights())
                     throw ValueError("connection '" + c.name() + "' has spectral weights, which stay spectral");
                 if (c.kind() != ConnKind::Compare && c.kind() != ConnKind::Copy) c.weights().densify();
             })
        .def("pattern_id", [](const Connection& c, const FArray& a) { return c.pattern_id(to_vec(a, c.source_size(), "pattern")); })
        .def_property_readonly("frozen", &Connection::frozen,
                               "True once freeze_long_term() made its weights long-term memory (separated layout).")
        .def_property_readonly("long_term_keys", &Connection::long_term_keys,
                               "Distinct source patterns its long-term memory holds.")
        .def("set_lesion", &Connection::set_lesion, py::arg("fraction"), py::arg("seed") = 0, py::arg("colours") = 16,
             "Removes round(fraction x source units) synapses of every target unit, chosen at random (seeded) "
             "once for each of `colours` classes of target units (0 restores them). ValueError for a fraction "
             "outside [0, 1] or one that rounds to no synapse (below 1 / (2 x source units)).")
        .def_property_readonly("lesioned", [](const Connection& c) { return c.lesion().fraction(); },
                               "The fraction of its synapses removed: removed / existing synapses, exactly.")
        .def_property_readonly("lesion", [](const Connection& c) {
                 const Lesion& l = c.lesion();
                 py::dict d;
                 d["asked"] = l.asked;
                 d["fraction"] = l.fraction();
                 d["removed"] = l.removed;
                 d["synapses"] = l.synapses;
                 d["per_unit"] = l.per_unit;
                 d["classes"] = l.colours;
                 return d;
             }, "The lesion: asked and removed fraction, removed and existing synapses, synapses each target unit "
                "loses (per_unit) and classes of target units.")
        .def("recall_probe", [](const Connection& c, const std::vector<std::string>& symbols, double flip, uint64_t seed,
                                int max_iters, bool long_term_only) {
                 std::vector<int> ids;
                 for (const auto& s : symbols) ids.push_back(c.target().codebook().index(s));
                 std::vector<int> ok;
                 {
                     py::gil_scoped_release release;
                     ok = c.recall_probe(ids, flip, seed, max_iters, long_term_only);
                 }
                 py::array_t<bool> a(static_cast<py::ssize_t>(ok.size()));
                 auto m = a.mutable_unchecked<1>();
                 for (std::size_t i = 0; i < ok.size(); ++i) m(static_cast<py::ssize_t>(i)) = ok[i] != 0;
                 return a;
             }, py::arg("symbols"), py::arg("flip") = 0.1, py::arg("seed") = 0, py::arg("max_iters") = 50,
             py::arg("long_term_only") = false,
             "For each symbol, a cue with that fraction of units flipped (seeded) is iterated through this auto "
             "connection; True where it ends exactly at the symbol's pattern. Changes nothing.");

    m.def("state_difference", [](Network& a, Network& b) {
              py::dict d;
              for (const auto& [name, diff] : state_difference(a, b)) d[py::str(name)] = diff;
              return d;
          }, py::arg("a"), py::arg("b"),
          "How far two networks with the same regions are apart now: {region: largest |a_i - b_i| of the "
          "outputs}, exactly 0.0 where equal. ValueError (ShapeError) if the regions differ.");

    py::class_<Network>(m, "Network", "Regions, connections and gates, stepped in timesteps.")
        .def(py::init([](uint64_t seed, bool symbolic, const std::string& representation) {
                 // The network-wide switch: the names a connection takes, but "auto" and
                 // "spectral" are one default (spectral where the codes allow it).
                 return std::make_unique<Network>(seed, symbolic, parse_enum("representation", representation, kReps));
             }),
             py::arg("seed") = 0, py::arg("symbolic") = false, py::arg("representation") = "spectral",
             "A network. `representation` is the weights of every connection added with representation='auto' "
             "(the default), on the same codes: 'spectral' (or 'auto'): spectral between regions with orthogonal "
             "or Hadamard codes, else low-rank while smaller, then dense; 'lowrank': low-rank where the sources "
             "are discrete, dense where not; 'dense': dense everywhere. A connection's own representation, when "
             "not 'auto', is kept.")
        .def_property_readonly("symbolic", &Network::symbolic)
        .def_property_readonly("representation", [](const Network& n) {
                 return n.representation() == Representation::Auto ? std::string("spectral")
                                                                   : enum_name(n.representation(), kReps);
             }, "The network-wide representation switch (see the constructor).")
        .def_readwrite("converge_iters", &Network::converge_iters)
        .def_readwrite("record_events", &Network::record_events)
        .def_readwrite("self_check", &Network::self_check)
        .def_readwrite("check_high", &Network::check_high)
        .def_readwrite("check_low", &Network::check_low)
        .def("add_region", [](Network& n, const std::string& name, int size, const std::string& activation, double lam,
                              double threshold, double pad, double gain, const std::string& code,
                              const std::string& space, int blocks, bool flips) -> Region& {
                 RegionSpec s;
                 s.space = space;
                 s.blocks = blocks;
                 s.flips = flips;
                 s.name = name;
                 s.size = size;
                 s.activation = parse_enum("activation", activation, kActivations);
                 s.lambda = lam;
                 s.threshold = threshold;
                 s.pad = pad;
                 s.gain = gain;
                 s.code = parse_enum("code book kind", code, kCodes);
                 return n.region(n.add_region(s));
             }, py::arg("name"), py::arg("size"), py::arg("activation") = "sign", py::arg("lam") = 0.1,
             py::arg("threshold") = 0.5, py::arg("pad") = 0.9999, py::arg("gain") = 1.0, py::arg("code") = "random",
             py::arg("space") = "", py::arg("blocks") = 1, py::arg("flips") = false,
             py::return_value_policy::reference_internal,
             "Adds a region. code: random (dense), hadamard or orthogonal (spectral; `blocks` blocks, "
             "a power of two units each; `flips`: a seeded random sign flip per unit); regions of one "
             "`space` share their code book.")
        .def("add_connection", [](Network& n, const std::string& name, py::object sources, const std::string& target,
                                  const std::string& kind, const std::string& rule, const std::string& representation,
                                  double decay, double rate, const std::string& t, const std::string& f, bool record,
                                  bool decision) -> Connection& {
                 ConnectionSpec s;
                 s.name = name;
                 if (py::isinstance<py::str>(sources)) {
                     s.sources.push_back(sources.cast<std::string>());
                 } else {
                     for (py::handle h : sources) s.sources.push_back(h.cast<std::string>());
                 }
                 s.target = target;
                 s.kind = parse_enum("connection kind", kind, kKinds);
                 s.rule = parse_enum("learning rule", rule, kRules);
                 s.representation = parse_enum("representation", representation, kReps);
                 s.decay = decay;
                 s.rate = rate;
                 s.true_symbol = t;
                 s.false_symbol = f;
                 s.record = record;
                 s.decision = decision;
                 return n.connection(n.add_connection(s));
             }, py::arg("name"), py::arg("sources"), py::arg("target"), py::arg("kind") = "hetero",
             py::arg("rule") = "store_erase", py::arg("representation") = "auto", py::arg("decay") = 0.0,
             py::arg("rate") = 1.0, py::arg("true_symbol") = "true", py::arg("false_symbol") = "false",
             py::arg("record") = true, py::arg("decision") = false, py::return_value_policy::reference_internal)
        .def("add_gate", [](Network& n, const std::string& name, const std::string& kind, const std::string& connection,
                            const std::string& region, const std::string& src_context, const std::string& tgt_context,
                            bool src_stash, bool tgt_stash, const std::string& symbol, bool always_open) {
                 GateSpec g;
                 g.name = name;
                 g.kind = parse_enum("gate kind", kind, kGates);
                 g.connection = connection;
                 g.region = region;
                 g.src_context = src_context;
                 g.tgt_context = tgt_context;
                 g.src_stash = src_stash;
                 g.tgt_stash = tgt_stash;
                 g.symbol = symbol;
                 g.always_open = always_open;
                 return n.add_gate(g);
             }, py::arg("name"), py::arg("kind"), py::arg("connection") = "", py::arg("region") = "",
             py::arg("src_context") = "", py::arg("tgt_context") = "", py::arg("src_stash") = false,
             py::arg("tgt_stash") = false, py::arg("symbol") = "", py::arg("always_open") = false)
        .def("set_controller", &Network::set_controller, py::arg("gate_region"), py::arg("readout"))
        .def("guard", &Network::guard, py::arg("region"), py::arg("message"),
             "After every timestep that changes it, the region must hold a symbol of its code book "
             "(neural: decode similarity >= guard_threshold; symbolic: no junk), or the step raises "
             "CapacityError(.timestep, .region) with the message. Always on.")
        .def_readwrite("guard_threshold", &Network::guard_threshold)
        .def("region", py::overload_cast<const std::string&>(&Network::region), py::return_value_policy::reference_internal)
        .def("connection", py::overload_cast<const std::string&>(&Network::connection),
             py::return_value_policy::reference_internal)
        .def_property_readonly("regions", [](Network& n) {
            std::vector<std::string> v;
            for (int i = 0; i < n.num_regions(); ++i) v.push_back(n.region(i).name());
            return v;
        })
        .def_property_readonly("connections", [](Network& n) {
            std::vector<std::string> v;
            for (int i = 0; i < n.num_connections(); ++i) v.push_back(n.connection(i).name());
            return v;
        })
        .def_property_readonly("gates", [](Network& n) {
            std::vector<std::string> v;
            for (int i = 0; i < n.num_gates(); ++i) v.push_back(n.gate(i).spec.name);
            return v;
        })
        .def("add_symbol", [](Network& n, const std::string& region, const std::string& s, std::optional<FArray> pattern) {
                 Region& r = n.region(region);
                 if (pattern) return r.codebook().add(s, to_vec(*pattern, r.size(), "pattern for '" + s + "'"));
                 return r.codebook().add(s, n.rng());
             }, py::arg("region"), py::arg("symbol"), py::arg("pattern") = py::none(),
             "Adds a symbol to a region's code book (a fresh pattern unless one is given); returns its index.")
        .def("pattern", [](Network& n, const std::string& region) {
                 Region& r = n.region(region);
                 if (r.spectral()) return to_numpy(r.codebook().fresh(n.rng()));
                 const RegionSpec& s = r.spec();
                 return to_numpy(n.rng().pattern(r.size(), s.activation, s.lambda, s.pad));
             }, "A fresh pattern for the region: random from the network's seeded generator, or the next free "
                "orthogonal pattern of its space.")
        .def("activate", [](Network& n, const std::string& c, std::optional<std::string> sc, std::optional<std::string> tc) {
                 if (n.symbolic()) {
                     if (tc && !tc->empty()) throw ValueError("symbolic mode cannot emulate a target context");
                     n.connection(c).sym_activate(sc && !sc->empty() ? n.region(*sc).state_id() : -1);
                     return;
                 }
                 Masks m(n, sc, tc);
                 n.connection(c).activate(m.src, m.tgt);
             }, py::arg("connection"), py::arg("src_context") = py::none(), py::arg("tgt_context") = py::none())
        .def("compute", [](Network& n, const std::string& c, std::optional<std::string> sc, std::optional<std::string> tc) {
                 Masks m(n, sc, tc);
                 return to_numpy(n.connection(c).compute(m.src, m.tgt));
             }, py::arg("connection"), py::arg("src_context") = py::none(), py::arg("tgt_context") = py::none(),
             "The input the connection would give its target now (nothing is changed).")
        .def("learn", [](Network& n, const std::string& c, std::optional<std::string> sc, std::optional<std::string> tc,
                         bool ss, bool ts) {
                 if (n.symbolic()) {
                     if (tc && !tc->empty()) throw ValueError("symbolic mode cannot emulate a target context");
                     auto [id, fresh] = n.connection(c).sym_learn(sc && !sc->empty() ? n.region(*sc).state_id() : -1, ss, ts);
                     return py::make_tuple(id, fresh);
                 }
                 Masks m(n, sc, tc);
                 auto [id, fresh] = n.connection(c).learn(m.src, m.tgt, ss, ts);
                 return py::make_tuple(id, fresh);
             }, py::arg("connection"), py::arg("src_context") = py::none(), py::arg("tgt_context") = py::none(),
             py::arg("src_stash") = false, py::arg("tgt_stash") = false)
        .def("flash", [](Network& n, const std::string& c, const FArray& X, const FArray& Y) {
                 Connection& conn = n.connection(c);
                 Mat Xm = rows_to_cols(X, conn.source_size(), "flash sources of '" + c + "'");
                 Mat Ym = rows_to_cols(Y, conn.target().size(), "flash targets of '" + c + "'");
                 py::gil_scoped_release release;
                 conn.flash(Xm, Ym);
             }, py::arg("connection"), py::arg("sources"), py::arg("targets"),
             "Learns many pairs at once: row p of sources maps to row p of targets.")
        .def("converge", [](Network& n, const std::string& c, std::optional<int> max_iters) {
                 Connection& conn = n.connection(c);
                 const int it = max_iters ? *max_iters : n.converge_iters;
                 if (n.symbolic()) return conn.sym_converge();
                 py::gil_scoped_release release;
                 return conn.converge(it);
             }, py::arg("connection"), py::arg("max_iters") = py::none())
        .def("cycle", [](Network& n) {
                 for (int i = 0; i < n.num_regions(); ++i) {
                     if (n.symbolic()) n.region(i).cycle_id();
                     else n.region(i).cycle();
                 }
             }, "Cycles every region.")
        .def("flash_symbols", [](Network& n, const std::string& c, const py::list& keys,
                                 const std::vector<std::string>& targets, std::optional<std::string> ctx_region,
                                 std::optional<py::object> contexts, bool mask_targets, double target_scale) {
                 Connection& conn = n.connection(c);
                 const std::size_t ns = conn.sources().size();
                 const std::size_t P = targets.size();
                 if (static_cast<std::size_t>(py::len(keys)) != P)
                     throw ShapeError("flash_symbols into '" + c + "': " + std::to_string(py::len(keys)) +
                                      " keys for " + std::to_string(P) + " targets");
                 std::vector<std::vector<int>> ids(P, std::vector<int>(ns));
                 for (std::size_t p = 0; p < P; ++p) {
                     py::handle k = keys[p];
                     std::vector<py::object> parts;
                     if (py::isinstance<py::str>(k) || k.is_none()) parts.push_back(py::reinterpret_borrow<py::object>(k));
                     else for (py::handle h : k) parts.push_back(py::reinterpret_borrow<py::object>(h));
                     if (parts.size() != ns)
                         throw ShapeError("flash_symbols into '" + c + "': key " + std::to_string(p) + " has " +
                                          std::to_string(parts.size()) + " parts for " + std::to_string(ns) + " sources");
                     for (std::size_t i = 0; i < ns; ++i)
                         ids[p][i] = parts[i].is_none() ? kAbsent
                                                       : conn.sources()[i]->codebook().index(parts[i].cast<std::string>());
                 }
                 std::vector<int> tgt(P), ctx;
                 for (std::size_t p = 0; p < P; ++p) tgt[p] = conn.target().codebook().index(targets[p]);
                 Region* cr = nullptr;
                 if (ctx_region && !ctx_region->empty()) {
                     cr = &n.region(*ctx_region);
                     ctx.assign(P, -1);
                     if (!contexts || contexts->is_none()) throw ValueError("flash_symbols: contexts needed with a context region");
                     if (py::isinstance<py::str>(*contexts)) {
                         ctx.assign(P, cr->codebook().index(contexts->cast<std::string>()));
                     } else {
                         py::list cl = contexts->cast<py::list>();
                         if (static_cast<std::size_t>(py::len(cl)) != P) throw ShapeError("flash_symbols: one context per key");
                         for (std::size_t p = 0; p < P; ++p)
                             ctx[p] = cl[p].is_none() ? -1 : cr->codebook().index(cl[p].cast<std::string>());
                     }
                     if (cr->size() != conn.source_size())
                         throw ShapeError("flash_symbols into '" + c + "': context region '" + cr->name() + "' has " +
                                          std::to_string(cr->size()) + " units, the source " +
                                          std::to_string(conn.source_size()));
                 }
                 if (mask_targets && cr && cr->size() != conn.target().size())
                     throw ShapeError("flash_symbols into '" + c + "': masked targets need a target of the context's size");
                 if (n.symbolic()) {
                     conn.sym_flash(ids, tgt, ctx);
                     return;
                 }
                 const float scale = static_cast<float>(target_scale);
                 if (conn.spectral()) {
                     // Patterns as code coefficients: nothing the size of a region x patterns.
                     std::vector<Spec> X(P), Y(P);
                     for (std::size_t p = 0; p < P; ++p) {
                         int off = 0;
                         for (std::size_t i = 0; i < ns; ++i) {
                             const Region& src = *conn.sources()[i];
                             if (ids[p][i] != kAbsent) {
                                 const Spec& part = src.codebook().spec(ids[p][i]);
                                 for (std::size_t k = 0; k < part.nnz(); ++k) X[p].push(part.idx[k] + off, part.val[k]);
                             }
                             off += src.size();
                         }
                         const Region& t = conn.target();
                         Y[p] = t.spectral() ? t.codebook().spec(tgt[p]) : Spec{};
                         if (!t.spectral()) {
                             const Vec y = t.codebook().pattern(tgt[p]);
                             for (Eigen::Index u = 0; u < y.size(); ++u)
                                 if (y[u] != 0.0f) Y[p].push(static_cast<int>(u), y[u]);
                         }
                         if (cr && ctx[p] >= 0) {
                             const Mask m = mask_of_spec(*cr, cr->codebook().spec(ctx[p]));
                             X[p] = mask_coefficients(X[p], *conn.sources()[0]->basis(), m);
                             if (mask_targets) Y[p] = mask_coefficients(Y[p], *t.basis(), m);
                         }
                         if (scale != 1.0f) Y[p] = scaled(Y[p], scale);
                     }
                     py::gil_scoped_release release;
                     conn.flash_spec(X, Y);
                     return;
                 }
                 Mat X = Mat::Zero(conn.source_size(), static_cast<Eigen::Index>(P));
                 Mat Y(conn.target().size(), static_cast<Eigen::Index>(P));
                 for (std::size_t p = 0; p < P; ++p) {
                     Eigen::Index off = 0;
                     for (std::size_t i = 0; i < ns; ++i) {
                         const Region& src = *conn.sources()[i];
                         if (ids[p][i] != kAbsent) X.col(p).segment(off, src.size()) = src.codebook().pattern(ids[p][i]);
                         off += src.size();
                     }
                     Y.col(p) = conn.target().codebook().pattern(tgt[p]);
                     if (cr && ctx[p] >= 0) {
                         const Vec m = (cr->codebook().pattern(ctx[p]).array() != 0.0f).cast<float>();
                         X.col(p).array() *= m.array();
                         if (mask_targets) Y.col(p).array() *= m.array();
                     }
                     Y.col(p) *= scale;
                 }
                 py::gil_scoped_release release;
                 conn.flash(X, Y);
             }, py::arg("connection"), py::arg("keys"), py::arg("targets"), py::arg("context_region") = py::none(),
             py::arg("contexts") = py::none(), py::arg("mask_targets") = false, py::arg("target_scale") = 1.0,
             "Learns symbol associations: keys[p] (one symbol or None per source) -> targets[p], "
             "optionally under context symbols of a context region (mask_targets: the targets are masked "
             "by the same context; target_scale multiplies them). Works in both modes.")
        .def("noise", [](Network& n, const std::string& region) {
                 Region& r = n.region(region);
                 if (r.spectral()) {
                     r.clamp_spec(r.target_preactivation(r.codebook().fresh_spec()));
                     return;
                 }
                 const RegionSpec& s = r.spec();
                 r.clamp(r.target_preactivation(n.rng().pattern(r.size(), s.activation, s.lambda, s.pad)));
             })
        .def("controller_gates", [](Network& n) {
                 std::vector<std::string> v;
                 for (int i : n.controller_gates()) v.push_back(n.gate(i).spec.name);
                 return v;
             })
        .def("step", [](Network& n, std::optional<py::iterable> open) {
                 if (open) {
                     std::vector<int> ids = gate_ids(n, *open);
                     return n.step(&ids);
                 }
                 return n.step(nullptr);
             }, py::arg("open") = py::none(), "One timestep; returns True if a halt gate fired.")
        .def("take_printed", [](Network& n) { return outputs_list(n.take_printed()); })
        .def("feed", &Network::feed, py::arg("inputs"), "Queues input symbols for read gates.")
        .def_property_readonly("pending_inputs", &Network::pending_inputs)
        .def("run", [](Network& n, long long max_steps, std::vector<std::string> inputs, long long chunk) {
                 if (max_steps < 0) throw ValueError("max_steps must be non-negative");
                 if (chunk <= 0) throw ValueError("chunk must be positive");
                 n.feed(inputs);
                 const std::size_t queued = n.pending_inputs();
                 std::vector<Output> outs;
                 long long steps = 0;
                 StopReason reason = StopReason::MaxSteps;
                 while (steps < max_steps) {
                     RunResult r;
                     {
                         py::gil_scoped_release release;
                         r = n.run(std::min(chunk, max_steps - steps));
                     }
                     steps += r.steps;
                     outs.insert(outs.end(), r.outputs.begin(), r.outputs.end());
                     reason = r.reason;
                     if (reason != StopReason::MaxSteps) break;
                     if (PyErr_CheckSignals() != 0) throw py::error_already_set();
                 }
                 py::dict d;
                 d["steps"] = steps;
                 d["reason"] = enum_name(reason, kReasons);
                 d["outputs"] = outputs_list(outs);
                 d["inputs_used"] = queued - n.pending_inputs();
                 return d;
             }, py::arg("max_steps"), py::arg("inputs") = std::vector<std::string>{}, py::arg("chunk") = 20000,
             "Steps under the controller until a halt gate, max_steps, or a read with no input left.")
        .def("freeze_long_term", &Network::freeze_long_term,
             "Separated layout: what every connection holds becomes long-term memory; learning from now on "
             "writes short-term memory only.")
        .def("clear_short_term", &Network::clear_short_term,
             "Forgets everything learned since freeze_long_term() and frees the patterns handed out since.")
        .def_property_readonly("separated", &Network::separated)
        .def("set_unit_noise", &Network::set_unit_noise, py::arg("regions"), py::arg("rate"), py::arg("seed") = 0,
             "After each cycle every unit of these sign regions flips with probability `rate` (own generator).")
        .def_property_readonly("unit_noise_rate", &Network::unit_noise_rate)
        .def_property_readonly("unit_flips", &Network::unit_flips, "Units flipped by unit noise so far.")
        .def_property_readonly("time", &Network::time)
        .def("reset_counts", &Network::reset_counts)
        .def("gate_counts", [](Network& n) {
            py::dict gates;
            for (int i = 0; i < n.num_gates(); ++i) gates[py::str(n.gate(i).spec.name)] = n.gate_counts()[i];
            return gates;
        }, "How many times each gate opened: stats()['gates'] alone, without the per-connection "
           "sizes stats() adds up (whose cost grows with what the network learned).")
        .def("region_sizes", [](Network& n) {
            py::dict d;
            for (int i = 0; i < n.num_regions(); ++i) d[py::str(n.region(i).name())] = n.region(i).size();
            return d;
        }, "Each region's number of units, by name.")
        .def("stats", [](Network& n) {
            py::dict gates, conns;
            for (int i = 0; i < n.num_gates(); ++i) gates[py::str(n.gate(i).spec.name)] = n.gate_counts()[i];
            for (int i = 0; i < n.num_connections(); ++i)
                conns[py::str(n.connection(i).name())] = connection_stats(n.connection(i));
            py::dict d;
            d["time"] = n.time();
            d["gates"] = gates;
            d["connections"] = conns;
            return d;
        })
        .def("events", [](Network& n) {
            const auto& ev = n.events();
            const auto count = static_cast<py::ssize_t>(ev.size());
            py::array_t<long long> t(count);
            py::array_t<int> kind(count), conn(count), pat(count), detail(count);
            auto pt = t.mutable_unchecked<1>();
            auto pk = kind.mutable_unchecked<1>();
            auto pc = conn.mutable_unchecked<1>();
            auto pp = pat.mutable_unchecked<1>();
            auto pd = detail.mutable_unchecked<1>();
            for (py::ssize_t i = 0; i < count; ++i) {
                pt(i) = ev[i].t;
                pk(i) = static_cast<int>(ev[i].kind);
                pc(i) = ev[i].connection;
                pp(i) = ev[i].pattern;
                pd(i) = ev[i].detail;
            }
            py::dict d;
            d["t"] = t;
            d["kind"] = kind;
            d["connection"] = conn;
            d["pattern"] = pat;
            d["detail"] = detail;
            return d;
        }, "The event log: learning (kind 0) and retrieval (kind 1) events as numpy arrays (empty unless "
           "record_events was on).")
        .def("clear_events", &Network::clear_events,
             "Forget the events so far: the log, and the summaries, whose windows start again.")
        .def("track_lifespans", &Network::track_lifespans, py::arg("connection"),
             "Keep the lifespans of the connection's patterns in the summaries, so that lifespans() "
             "needs no event log for it.")
        .def("set_window_marker", &Network::set_window_marker, py::arg("symbol"),
             "The symbol whose print opens a second summary window, at the step that prints it, and "
             "again at each print ('' for none).")
        .def_property_readonly("marked_since", &Network::marked_since,
                               "The timestep the marked summary window starts at (-1: not yet).")
        .def("event_counts", [](Network& n, long long since) {
            const auto counts = n.event_counts(since);
            py::dict d;
            for (int i = 0; i < n.num_connections(); ++i)
                d[py::str(n.connection(i).name())] =
                    py::make_tuple(counts[i].learnings, counts[i].fresh, counts[i].retrievals);
            return d;
        }, py::arg("since") = 0,
             "Per connection (learnings, new patterns learned, retrievals) over the events at or after "
             "timestep `since` (since the last clear). Kept as the events happen from the last clear and "
             "from the window marker's print; any other `since` needs the event log (record_events), "
             "else EngineValueError.")
        .def("lifespans", [](Network& n, const std::string& connection, long long since) {
            const auto spans = n.lifespans(n.connection_index(connection), since);
            py::array_t<long long> out({static_cast<py::ssize_t>(spans.size()), static_cast<py::ssize_t>(3)});
            auto o = out.mutable_unchecked<2>();
            for (py::ssize_t i = 0; i < static_cast<py::ssize_t>(spans.size()); ++i) {
                o(i, 0) = spans[i].pattern;
                o(i, 1) = spans[i].born;
                o(i, 2) = spans[i].last;
            }
            return out;
        }, py::arg("connection"), py::arg("since") = 0,
             "Lifespans of the connection's patterns first learned at or after `since`: rows (pattern, "
             "first learned, last learned or retrieved), in ascending pattern id.");

    py::class_<Lockstep>(m, "Lockstep",
                         "Check mode: a neural network and its symbolic emulation stepped together; stops at "
                         "the first timestep where the neural one opens other gates, prints another symbol or "
                         "holds a state that decodes to another symbol than the emulator's.")
        .def(py::init<Network&, Network&, std::vector<std::string>, float, float>(), py::arg("neural"),
             py::arg("emulated"), py::arg("skip") = std::vector<std::string>{}, py::arg("sure") = 0.8f,
             py::arg("threshold") = 0.5f, py::keep_alive<1, 2>(), py::keep_alive<1, 3>())
        .def("feed", &Lockstep::feed, py::arg("inputs"), "Queues input symbols for both networks.")
        .def("run", [](Lockstep& l, long long max_steps) {
                 if (max_steps < 0) throw ValueError("max_steps must be non-negative");
                 LockstepResult r;
                 {
                     py::gil_scoped_release release;
                     r = l.run(max_steps);
                 }
                 py::dict d;
                 d["steps"] = r.steps;
                 d["reason"] = enum_name(r.reason, kReasons);
                 d["outputs"] = outputs_list(r.outputs);
                 if (r.mismatch) {
                     py::dict mm;
                     mm["timestep"] = r.mismatch->timestep;
                     mm["region"] = r.mismatch->region;
                     mm["neural"] = r.mismatch->neural;
                     mm["emulated"] = r.mismatch->emulated;
                     mm["similarity"] = r.mismatch->similarity;
                     d["mismatch"] = mm;
                 } else {
                     d["mismatch"] = py::none();
                 }
                 return d;
             }, py::arg("max_steps"),
             "Steps both until a halt, max_steps, a read with no input left or the first mismatch.")
        .def_property_readonly("steps", &Lockstep::steps);
}
