#include "layers/affine_coupling.h"

#include "layers/flow_registry.h"

namespace flowclas {

template <typename T>
AffineCoupling<T>::AffineCoupling(int64_t channels, const SubnetFactory<T>& subnet, int block,
                                  CouplingOptions options)
    : AffineCouplingBase<AffineCoupling<T>, T>(channels, options) {
  subnet_ = this->AddChild("subnet", subnet(this->c1(), 2 * this->c2(), block));
}

// The base's member templates are defined in the header, so the class instantiations suffice.
template class FlowLayerBase<AffineCoupling<float>, float>;
template class FlowLayerBase<AffineCoupling<double>, double>;
template class AffineCoupling<float>;
template class AffineCoupling<double>;

namespace {

struct AffineCouplingOptions {
  SubnetKind subnet = SubnetKind::kResidual;
  double clamp = 2;
  SoftClampKind clamp_kind = SoftClampKind::kTanh;
};

template <typename V>
void AffineCouplingFields(V& v, AffineCouplingOptions& o) {
  v("subnet", o.subnet, "the subnet giving (s_raw, t) from x1 (layers/subnets.h)");
  v("clamp", o.clamp, "the soft clamp c of s = c tanh(s_raw)");
  v("clamp_kind", o.clamp_kind, "tanh: c tanh(s_raw); tanh_scaled: c tanh(s_raw / c)");
}

}  // namespace

const FlowLayerType& AffineCouplingType() {
  static const FlowLayerType type = MakeFlowLayerType<AffineCouplingOptions>(
      {"affine_coupling", "coupling",
       "affine coupling y2 = x2 exp(s) + t, (s, t) = subnet(x1) (FrEIA's AffineCouplingOneSided)"},
      [](auto& v, AffineCouplingOptions& o) { AffineCouplingFields(v, o); },
      [](const AffineCouplingOptions& o, int64_t channels) -> std::string {
        if (!(o.clamp > 0)) return "option clamp: must be > 0, got " + OptionText(o.clamp);
        if (channels == 1) return "needs at least 2 channels to split, got 1";
        return "";
      },
      [](auto tag, const AffineCouplingOptions& o, const FlowLayerBuild& b) {
        using T = typename decltype(tag)::type;
        return std::make_unique<AffineCoupling<T>>(
            b.channels, MakeSubnetFactory<T>(o.subnet, b.rng), b.block,
            CouplingOptions{.clamp = o.clamp, .clamp_kind = o.clamp_kind});
      });
  return type;
}

}  // namespace flowclas
