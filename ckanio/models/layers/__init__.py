"""Building blocks shared by the networks: the Chebyshev-KAN convolution (eq. 1-4), EKSA (eq. 5-8)
and its kernels. No registry here: layers are not models."""
