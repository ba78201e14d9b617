"""Particle-resolved DNS of the gas-solid HCS: D3Q19 TRT lattice Boltzmann with moving spheres.

Modules: :mod:`.lattice` (D3Q19 constants, TRT rates), :mod:`.kernels_cpu` (numba, parallel
CPU), :mod:`.kernels_cuda` (numba.cuda) and :mod:`.particles_cuda` (the particles on the GPU),
:mod:`.solid_map` (solid nodes of the spheres), :mod:`.stokes` (the drag of a fixed sphere
array and its references), :mod:`.bounce_back` (bounce-back, momentum exchange),
:mod:`.covering` (refill, covered nodes), :mod:`.contacts` (lubrication, hard-sphere
collisions), :mod:`.solver` (units, time step), :mod:`.hcs` (the HCS run: output contract,
progress, checkpoints, resume), :mod:`.validate` (drag of a simple cubic array against Zick &
Homsy, momentum), :mod:`.bench` (MLUPS).

Status (what is implemented and how it is tested):

* Fluid: D3Q19 TRT (magic parameter, default 3/16), periodic, float64/float32, fused
  pull-stream-collide kernels on CPU (numba) and CUDA (numba.cuda; tested only in numba's CUDA
  simulator on tiny grids, against the CPU kernels - no GPU run has been made). Checked against
  a plain numpy implementation (round-off), shear-wave viscosity, Poiseuille flow (exact with
  Lambda = 3/16).
* Particles: link bounce-back on moving spheres, momentum exchange with optional Wen et al.
  Galilean correction (on by default; it breaks exact momentum conservation by O(u^2), see
  Peng et al. 2017), refill of uncovered nodes, covering, lubrication below a gap cut-off with
  roughness ``epsilon``, event-driven hard-sphere collisions within a step with restitution.
* Validation commands: ``validate dns-drag`` (Zick & Homsy; measured at 10 nodes per diameter:
  -0.2% at phi = 0.131, -1.2% at phi = 0.245), ``dns-settling`` (a free sphere settling
  through the periodic cell: -1.5% at phi = 0.131) and ``dns-momentum`` (round-off without the
  Galilean correction).
* Drift removal (the paper's flux renormalisation) every ``drift_interval`` t*.
* Gas-solid HCS (phi 0.2, e 0.9, Re_T0 5, L* 8, resolution 8): the mean of three replicates
  within 8.7% of the HCSt closed form (target 15%; one replicate scatters by about 5%).
* Known gap: the CUDA path has never run on a GPU (only in numba's simulator).
* Run command ``run dns`` (contract output, checkpoints and resume, progress lines) and
  ``bench lbm``.

:mod:`.backend` is the method as a :class:`~hcsflow.backends.base.Backend` (``BACKEND``);
:mod:`.cli` adds its validation and benchmark commands. Nothing here compiles kernels at import.
"""
