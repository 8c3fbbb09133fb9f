#include "layers/affine_coupling.h"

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

}  // namespace flowclas
