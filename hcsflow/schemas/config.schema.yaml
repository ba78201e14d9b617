$schema: "https://json-schema.org/draft/2020-12/schema"
title: hcsflow configuration
description: >
  A study of the gas-solid homogeneous cooling system (HCS). Everything is nondimensional in the
  particle diameter d, the particle density rho_s and the initial granular temperature T0.
  Sweep keys (phi, restitution, re_t0, box_length) take one value or a list of values.
type: object
additionalProperties: false

$defs:
  phi:
    description: Mean solids volume fraction phi.
    type: number
    exclusiveMinimum: 0
    exclusiveMaximum: 0.5
  restitution:
    description: Normal coefficient of restitution e of particle-particle collisions.
    type: number
    exclusiveMinimum: 0
    maximum: 1
  re_t0:
    description: Initial thermal Reynolds number Re_T0 = rho_f d sqrt(T0)/mu_f.
    type: number
    exclusiveMinimum: 0
  box_length:
    description: Side L* = L/d of the periodic cubic box, in particle diameters.
    type: number
    exclusiveMinimum: 0
  rho_star:
    description: Density ratio rho* = rho_s/rho_f (1000 throughout the paper).
    type: number
    exclusiveMinimum: 0
    default: 1000.0
  t_end:
    description: End time t*_end = t_end sqrt(T0)/d of each run (200 in the paper).
    type: number
    exclusiveMinimum: 0
  k_form:
    description: >
      Form of the thermal drag R_diss = R0 + K(phi) Re_T: "mfix_exa" K = (0.096 + 0.142
      phi^0.212)/(1-phi)^4.454 (Yin et al. 2013), which reproduces Table 1 best; "sqrt_phi"
      K = sqrt(0.3 phi)/(1-phi)^3.6 (origin not traced); "mfix_21_3" the whole R_diss of MFiX
      21.3's GTSH (K = 0, R0 = 1 + 3 sqrt(phi/2) at phi <= 0.1). The full Wylie-Koch-Ladd R0
      otherwise.
    type: string
    enum: [mfix_exa, sqrt_phi, mfix_21_3]
    default: mfix_exa
  eps_m:
    description: Lubrication cut-off eps_m in R0(phi) of the thermal drag.
    type: number
    exclusiveMinimum: 0
    exclusiveMaximum: 1
    default: 0.01

  spectrum_variant:
    description: >
      Definition of spectral mode m used by the criteria: "sum" (the sum of |rho_k|^2, |J_k|^2 over
      round(|n|) = m, the paper's spectra), "average" (that sum over the number of vectors, the
      rule before December 2026), "floor" (the sum over floor(|n|) = m) or "axis" (the sum over
      n = +-m e_x, e_y, e_z). Every run file holds all four.
    type: string
    enum: [sum, average, floor, axis]
  momentum_part:
    description: Momentum spectrum of P1/P2 and t_vv; total P, or its part along k (longitudinal) or across it (transverse).
    type: string
    enum: [total, longitudinal, transverse]
  time_rule:
    description: >
      "by_t_end": unstable if the ratio reaches the threshold at or before t_end (the paper's
      verdict); "at_t_end": if it is at or above the threshold at t_end (the paper's error-bar
      paragraph). The TFM's dphi_max criterion is evaluated at t_end only.
    type: string
    enum: [by_t_end, at_t_end]
  replicate_rule:
    description: >
      "any": a size is unstable if any replicate alone is; "mean": the rule is applied to the
      replicate-mean spectra (or dphi_max); "fraction": the Kaplan-Meier fraction of replicates
      whose onset (t*_c; for the KT-TFM t*_dphi) is at or before t_end reaches
      fraction_threshold, and L*_c is where that fraction crosses it, with a bootstrap interval
      (docs/criteria.md). The fraction rule does not grow with the replicate count.
    type: string
    enum: [any, mean, fraction]
  fraction_threshold:
    description: 'Fraction rule: a size is unstable when the fraction of replicates clustered by t_end reaches it.'
    type: number
    exclusiveMinimum: 0
    maximum: 1
  confidence:
    description: Level of the fraction rule's bootstrap interval of L*_c and of the growth-rate intervals.
    type: number
    exclusiveMinimum: 0
    exclusiveMaximum: 1
  bootstrap_samples:
    description: Bootstrap resamples (replicates drawn with replacement within each size) of the fraction rule's L*_c.
    type: integer
    minimum: 10
  bootstrap_seed:
    description: Seed of the bootstrap, so that the interval is reproducible.
    type: integer
    minimum: 0
  growth_window:
    description: Width in t* of the least-squares fit of the exponential growth rate of R1 and P1 (after t*_vv; for the KT-TFM the window that ends at t_end).
    type: number
    exclusiveMinimum: 0
  ratio_threshold:
    description: Critical value of R1/R2 (clustering) and P1/P2 (velocity vortex).
    type: number
    exclusiveMinimum: 0
  dphi_threshold:
    description: 'TFM: dphi_max = (max phi - min phi)/phi must exceed it at t_end.'
    type: number
    minimum: 0
  slope_window:
    description: 'TFM: width in t* of the window before t_end over which dphi_max must rise (least-squares slope > 0); our reading of "increasing".'
    type: number
    exclusiveMinimum: 0
  criteria_rules:
    description: The time and replicate rule of one method's criterion.
    type: object
    additionalProperties: false
    properties:
      time_rule: {$ref: "#/$defs/time_rule"}
      replicate_rule: {$ref: "#/$defs/replicate_rule"}
  count_initial:
    description: Count a ratio at or above the threshold at the first output as an onset there (the rule before December 2026; only to reproduce older tables). Off, the initial state is never an onset.
    type: boolean

properties:
  seed:
    description: Default study seed; replicate k of a case uses a seed derived from it and k.
    type: integer
    minimum: 0
    default: 2026

  theory:
    description: HCSt theory, Table 1 and the T/T0 figure.
    type: object
    additionalProperties: false
    default: {}
    properties:
      phi:
        description: Solids fractions of Table 1.
        type: array
        minItems: 1
        items: {$ref: "#/$defs/phi"}
        default: [0.1, 0.2, 0.3]
      restitution:
        description: Restitution coefficients of Table 1.
        type: array
        minItems: 1
        items: {$ref: "#/$defs/restitution"}
        default: [0.9, 0.8]
      re_t0:
        description: Initial thermal Reynolds numbers of Table 1.
        type: array
        minItems: 1
        items: {$ref: "#/$defs/re_t0"}
        default: [5, 10, 30]
      rho_star: {$ref: "#/$defs/rho_star"}
      k_form: {$ref: "#/$defs/k_form"}
      eps_m: {$ref: "#/$defs/eps_m"}
      t_end:
        description: Last t* of the T/T0 figure.
        type: number
        exclusiveMinimum: 0
        default: 1000.0

  studies:
    description: >
      Sweeps of runs. Each study is one method over the product of its phi, restitution,
      re_t0 and box_length lists, with `replicates` runs per point.
    type: array
    default: []
    items:
      type: object
      additionalProperties: false
      required: [name, method, phi, restitution, re_t0, box_length]
      properties:
        name:
          description: Name of the study, used in output paths (letters, digits, '_' and '-').
          type: string
          pattern: "^[A-Za-z0-9_-]+$"
        method:
          description: Simulation method, one of hcsflow.backends.BACKENDS (dns, cfd_dem, tfm); hcsflow adds the list when it validates a config.
          type: string
        phi:
          type: array
          minItems: 1
          items: {$ref: "#/$defs/phi"}
        restitution:
          type: array
          minItems: 1
          items: {$ref: "#/$defs/restitution"}
        re_t0:
          type: array
          minItems: 1
          items: {$ref: "#/$defs/re_t0"}
        box_length:
          type: array
          minItems: 1
          items: {$ref: "#/$defs/box_length"}
        replicates:
          description: Number of replicates (independent initial states) per point.
          type: integer
          minimum: 1
          maximum: 1000
          default: 1
        seed:
          description: Study seed (defaults to the top-level seed).
          type: integer
          minimum: 0
        t_end: {$ref: "#/$defs/t_end", default: 200.0}
        rho_star: {$ref: "#/$defs/rho_star"}
        settings:
          description: Per-study overrides of the method's numerical settings (see the method's section).
          type: object
          default: {}
        criteria:
          description: Per-study overrides of the criteria (see the criteria section); t_end defaults to the study's t_end.
          type: object
          additionalProperties: false
          default: {}
          properties:
            t_end: {$ref: "#/$defs/t_end"}
            spectrum: {$ref: "#/$defs/spectrum_variant"}
            momentum: {$ref: "#/$defs/momentum_part"}
            time_rule: {$ref: "#/$defs/time_rule"}
            replicate_rule: {$ref: "#/$defs/replicate_rule"}
            ratio_threshold: {$ref: "#/$defs/ratio_threshold"}
            dphi_threshold: {$ref: "#/$defs/dphi_threshold"}
            slope_window: {$ref: "#/$defs/slope_window"}
            count_initial: {$ref: "#/$defs/count_initial"}
            fraction_threshold: {$ref: "#/$defs/fraction_threshold"}
            confidence: {$ref: "#/$defs/confidence"}
            bootstrap_samples: {$ref: "#/$defs/bootstrap_samples"}
            bootstrap_seed: {$ref: "#/$defs/bootstrap_seed"}
            growth_window: {$ref: "#/$defs/growth_window"}

  figures:
    description: The conditions the study's figures show (Figs. 1-3 of the paper); each figure draws whatever runs the studies hold there.
    type: object
    additionalProperties: false
    default: {}
    properties:
      fig1:
        description: 'Fig. 1: L*_c against phi at one Re_T0, a panel per restitution.'
        type: object
        additionalProperties: false
        default: {}
        properties:
          re_t0: {$ref: "#/$defs/re_t0", default: 5.0}
          restitution:
            type: array
            minItems: 1
            items: {$ref: "#/$defs/restitution"}
            default: [0.9, 0.8]
      fig2:
        description: 'Fig. 2: L*_c against Re_T0, a row per phi and a column per restitution.'
        type: object
        additionalProperties: false
        default: {}
        properties:
          phi:
            type: array
            minItems: 1
            items: {$ref: "#/$defs/phi"}
            default: [0.2, 0.3]
          restitution:
            type: array
            minItems: 1
            items: {$ref: "#/$defs/restitution"}
            default: [0.9, 0.8]
      fig3:
        description: 'Fig. 3: onset times t*_vv, t*_c against L* at one condition (paper: Re_T0 5, phi 0.3, e 0.9).'
        type: object
        additionalProperties: false
        default: {}
        properties:
          phi: {$ref: "#/$defs/phi", default: 0.3}
          restitution: {$ref: "#/$defs/restitution", default: 0.9}
          re_t0: {$ref: "#/$defs/re_t0", default: 5.0}
      stability:
        description: >
          The linear-theory figure (hcsflow.kinetic.linear_stability): the GTSH critical sizes L*_c of the
          vortex and clustering modes against phi at t* = 0 and at t_star, at fig1's Re_T0 and
          restitutions, with the simulated L*_c of the studies beside them.
        type: object
        additionalProperties: false
        default: {}
        properties:
          t_star:
            description: The time t* at which the theory's critical sizes are drawn beside t* = 0 (the paper decides at 200).
            type: number
            exclusiveMinimum: 0
            default: 200.0
          rho_star: {$ref: "#/$defs/rho_star", default: 1000.0}
          gas:
            description: >
              Gas model of the linearisation. two_fluid - the gas has inertia, viscosity and drag
              (the GTSH solver's model); at_rest - the gas stays unperturbed. Both give the same
              clustering sizes.
            type: string
            enum: [two_fluid, at_rest]
            default: two_fluid
      snapshot_radius:
        description: Radius in d of the local solids fraction that colours the spheres of the 3D pictures (centres within it, the sphere itself included).
        type: number
        exclusiveMinimum: 0
        default: 1.5

  criteria:
    description: >
      How stability is decided from the run files; the defaults are the paper's rules. Each can be
      changed afterwards with `hcsflow criteria` on the same run files, without rerunning. A
      method's name (dns, cfd_dem, tfm) holds its time_rule and replicate_rule; their defaults
      are the paper's rule for that method (its backend's criterion), which hcsflow adds when it
      validates a config.
    type: object
    additionalProperties: {$ref: "#/$defs/criteria_rules"}
    default: {}
    properties:
      spectrum: {$ref: "#/$defs/spectrum_variant", default: sum}
      momentum: {$ref: "#/$defs/momentum_part", default: total}
      ratio_threshold: {$ref: "#/$defs/ratio_threshold", default: 1.0}
      dphi_threshold: {$ref: "#/$defs/dphi_threshold", default: 0.01}
      slope_window: {$ref: "#/$defs/slope_window", default: 10.0}
      count_initial: {$ref: "#/$defs/count_initial", default: false}
      fraction_threshold: {$ref: "#/$defs/fraction_threshold", default: 0.5}
      confidence: {$ref: "#/$defs/confidence", default: 0.9}
      bootstrap_samples: {$ref: "#/$defs/bootstrap_samples", default: 1000}
      bootstrap_seed: {$ref: "#/$defs/bootstrap_seed", default: 0}
      growth_window: {$ref: "#/$defs/growth_window", default: 50.0}

  dns:
    description: Numerical settings of the lattice-Boltzmann DNS.
    type: object
    additionalProperties: false
    default: {}
    properties:
      resolution:
        description: Lattice nodes per particle diameter (the paper's DNS used about 10).
        type: integer
        minimum: 4
        maximum: 64
        default: 10
      radius_calibration:
        description: >
          How the input radius of the spheres' solid map is chosen. hydrodynamic: the radius
          whose hydrodynamic radius (Stokes drag in a dilute periodic cell, averaged over 8
          sub-grid positions) is d/2 at the run's resolution, from the calibration table
          committed for 4 to 12 nodes per d (hcsflow/backends/dns/radius_table.py;
          another resolution is refused with how to add it); input: d/2 itself, which makes
          the spheres hydrodynamically larger or smaller by up to 1.5 per cent. Both are
          recorded in the run file (input_radius, hydrodynamic_radius, in d); collisions and
          lubrication act at distance d in both.
        type: string
        enum: [hydrodynamic, input]
        default: hydrodynamic
      boundary:
        description: >
          How the spheres meet the fluid. bounce_back: link bounce-back on the solid map (the
          checks of docs/dns.md). psm: the partially saturated method (Noble and Torczynski
          1998, solid fraction per node, CPU only; about half the cost of a step; with
          radius_calibration hydrodynamic its input radius is calibrated at the start of each
          run at the run's tau, as its surface moves with tau; its drag, settling, momentum and
          HCS checks are in docs/dns.md).
          Recorded in the run file.
        type: string
        enum: [bounce_back, psm]
        default: bounce_back
      magic:
        description: TRT magic parameter Lambda.
        type: number
        exclusiveMinimum: 0
        default: 0.1875
      device:
        description: Where the lattice runs.
        type: string
        enum: [cpu, cuda]
        default: cpu
      dtype:
        description: Floating-point type of the lattice.
        type: string
        enum: [float64, float32]
        default: float64
      velocity_scale:
        description: sqrt(T0) in lattice units (the particle Mach number is about 3 times it).
        type: number
        exclusiveMinimum: 0
        maximum: 0.0334
        default: 0.03
      output_interval:
        description: Interval in t* between temperature and spectra outputs.
        type: number
        exclusiveMinimum: 0
        default: 1.0
      lub_cutoff:
        description: Gap below which the lubrication correction acts, in lattice units.
        type: number
        exclusiveMinimum: 0
        default: 0.5
      epsilon:
        description: Lubrication roughness (gap at which the correction saturates), in d.
        type: number
        exclusiveMinimum: 0
        default: 0.01
      drift_interval:
        description: Interval in t* between removals of the mean particle and fluid momentum (the paper's flux renormalisation); 0 turns it off.
        type: number
        minimum: 0
        default: 1.0
      galilean_correction:
        description: Add the Galilean-invariant momentum-exchange correction (Wen et al. 2014); it conserves momentum only to O(u^2), the drift removal takes that out.
        type: boolean
        default: true
      checkpoint_minutes:
        description: Wall-clock minutes between checkpoints (populations and particles); an interrupted run resumes from the last one.
        type: number
        exclusiveMinimum: 0
        default: 10.0

  cfd_dem:
    description: Numerical settings of CFD-DEM (LIGGGHTS + periodic gas solver).
    type: object
    additionalProperties: false
    default: {}
    properties:
      dem_substeps:
        description: DEM steps per coupling step, dt_coll/dt_dem (20 in the paper).
        type: integer
        minimum: 1
        maximum: 1000
        default: 20
      cell_size:
        description: >
          Gas-grid cell size in particle diameters: the grid has round(L*/cell_size) cells per
          side (at least 2), of side L*/n. Default 1 d, with the Gaussian kernel of FWHM 1 d
          (kernel); the trilinear kernel was run on 2-d cells, its default before.
        type: number
        exclusiveMinimum: 0
        default: 1.0
      skin:
        description: LIGGGHTS neighbour-list skin in particle diameters.
        type: number
        exclusiveMinimum: 0
        maximum: 2
        default: 0.25
      drift_interval:
        description: Interval in t* between removals of the mean particle and gas momentum.
        type: number
        exclusiveMinimum: 0
        default: 1.0
      output_interval:
        description: Interval in t* between temperature and spectra outputs.
        type: number
        exclusiveMinimum: 0
        default: 0.5
      snapshot_interval:
        description: Interval in t* between particle snapshots (netCDF); 0 writes none.
        type: number
        minimum: 0
        default: 0.0
      checkpoint_minutes:
        description: Wall-clock minutes between checkpoints (LIGGGHTS state and gas state).
        type: number
        exclusiveMinimum: 0
        default: 5.0
      coll_fraction:
        description: tau_coll(0)/dt_coll, the stiffness of the contacts (10 in the paper).
        type: number
        minimum: 2
        maximum: 1000
        default: 10.0
      gas_advection:
        description: Include the gas's advection term div(eps u u) (explicit, conservative).
        type: boolean
        default: true
      thermal_drag:
        description: >
          Viscous damping of each particle's velocity relative to its neighbours: "none" (the
          paper's CFD-DEM, the mean drag law only) or "wylie" (damped by R_diss = R0 + K Re_T
          of Wylie, Koch & Ladd, as the GTSH model's thermal drag; docs/cfd_dem.md).
        type: string
        enum: [none, wylie]
        default: none
      k_form:
        description: >
          K(phi) form of R_diss in the thermal drag (thermal_drag "wylie"): "mfix_exa" or
          "sqrt_phi" (the K forms of the top-level k_form; MFiX 21.3's is the TFM's only).
        type: string
        enum: [mfix_exa, sqrt_phi]
        default: mfix_exa
      eps_m:
        description: Lubrication cut-off of R0(phi) in the thermal drag (thermal_drag "wylie").
        $ref: "#/$defs/eps_m"
      pressure_force:
        description: >
          Apply the pressure-gradient force -V_p grad p_g of the gas on every particle (MFiX-DEM's
          default, as the paper's CFD-DEM), from the projection's pressure and with its reaction
          in the gas; false leaves the pressure on the gas only.
        type: boolean
        default: true
      kernel:
        description: >
          The particle-gas kernel (deposition of the solids and of the drag reaction, and the
          gas velocity and pressure gradient a particle sees): "trilinear" (cloud-in-cell over
          the 8 nearest cell centres, the family of Garg et al. 2012 that MFiX-DEM uses: its
          width is the cell), "gaussian" (the trilinear kernel followed by a Gaussian filter
          of full width at half maximum kernel_width, applied to the cell fields in Fourier
          space: a width in d that does not change when the grid is refined; Sun & Xiao 2015,
          Capecelatro & Desjardins 2013; not with thermal_drag "wylie"), or "cell" (nearest
          cell: a particle's volume, drag and reaction go to the one cell that holds its
          centre, and it sees that cell's gas velocity and pressure gradient, as a CFD-DEM
          without interpolation does). The default, the Gaussian of FWHM 1 d on cells of 1 d,
          is the choice of the rule in docs/cfd_dem.md (closest to the resolved DNS's mode
          damping among the settings whose results do not move beyond the replicate scatter
          when the grid changes); up to 2026-12-24 the default was trilinear on cells of 2 d,
          and the CFD-DEM results in docs/paper-scale/ that say so ran with it.
        type: string
        enum: [trilinear, gaussian, cell]
        default: gaussian
      viscous_stress:
        description: >
          The gas's viscous stress: "laplacian" (mu lap(eps u), implicit: the approximation
          CFD-DEM codes commonly make, which drops the gradients of eps and the bulk part) or
          "volume_averaged" (the divergence of eps tau, tau = mu (grad u + grad u^T - 2/3
          div(u) I), of the volume-averaged equations: the laplacian implicit plus the
          difference explicit, computed spectrally each coupling step).
        type: string
        enum: [laplacian, volume_averaged]
        default: laplacian
      kernel_width:
        description: Full width at half maximum of the Gaussian kernel in d (kernel "gaussian"); its standard deviation is kernel_width / (2 sqrt(2 ln 2)) = 0.4247 kernel_width.
        type: number
        exclusiveMinimum: 0
        default: 1.0
      phi_max:
        description: Largest local solids fraction fed to the drag law (caps the Beetstra correlation in dense spots).
        type: number
        exclusiveMinimum: 0
        maximum: 0.74
        default: 0.64

  tfm:
    description: >
      Numerical settings of the KT-TFM: the built-in GTSH two-fluid solver (solver gtsh, the
      default) or OpenFOAM reactingTwoPhaseEulerFoam (solver openfoam); keys marked "openfoam
      solver" or "gtsh solver" apply to that solver only.
    type: object
    additionalProperties: false
    default: {}
    properties:
      solver:
        description: >
          KT-TFM solver. gtsh - the built-in GTSH two-fluid model (staggered grid, first-order
          upwind, semi-implicit drag and gas-pressure projection), every gas-solid term and
          transport coefficient evaluated with each cell's own phi and Theta; openfoam - OpenFOAM
          v1912 reactingTwoPhaseEulerFoam with a thermal-drag correction uniform in space (kept
          for comparison).
        type: string
        enum: [gtsh, openfoam]
        default: gtsh
      cell_size:
        description: Grid cell size in particle diameters (the paper's grid is 1 d).
        type: number
        exclusiveMinimum: 0
        default: 1.0
      filter_width:
        description: >
          Width in d of the Gaussian filter of the initial particle state onto the grid ("a
          Gaussian filter with a width of four particle diameters"); filter_width_meaning says
          which width it is.
        type: number
        exclusiveMinimum: 0
        default: 4.0
      filter_width_meaning:
        description: >
          What filter_width measures: "fwhm" (the default; full width at half maximum, sigma =
          width/2.355) or "sigma" (the standard deviation). The paper does not say; docs/tfm.md
          measures what it moves.
        type: string
        enum: [fwhm, sigma]
        default: fwhm
      diameter:
        description: Particle diameter d in metres for OpenFOAM's SI units.
        type: number
        exclusiveMinimum: 0
        default: 1.0e-4
      gas_density:
        description: Gas density in kg/m^3 for OpenFOAM's SI units.
        type: number
        exclusiveMinimum: 0
        default: 1.2
      gas_viscosity:
        description: Gas dynamic viscosity in Pa s for OpenFOAM's SI units.
        type: number
        exclusiveMinimum: 0
        default: 1.8e-5
      output_interval:
        description: Interval in t* between diagnostics outputs.
        type: number
        exclusiveMinimum: 0
        default: 0.5
      time_step:
        description: Largest time step in t* (lowered to keep the Courant number below max_courant).
        type: number
        exclusiveMinimum: 0
        default: 0.02
      max_courant:
        description: Courant-number limit of the adaptive time step.
        type: number
        exclusiveMinimum: 0
        maximum: 1
        default: 0.3
      thermal_drag:
        description: >
          openfoam solver - gtsh corrects OpenFOAM's 3 beta Theta drag sink to the GTSH R_diss damping
          (fvOptions schedule); openfoam leaves OpenFOAM's own.
        type: string
        enum: [gtsh, openfoam]
        default: gtsh
      schedule_tolerance:
        description: openfoam solver - largest relative change of sqrt(T/T0) within one segment of the thermal-drag correction.
        type: number
        exclusiveMinimum: 0
        maximum: 0.5
        default: 0.01
      n_modes:
        description: Spectral modes written (needs cells per side >= 2 n_modes + 1).
        type: integer
        minimum: 2
        default: 3
      gas_stress:
        description: >
          Gas viscous stress of the built-in GTSH solver: "volume_averaged" (the default)
          div(eps_g tau_g) with eps_g = 1 - phi, as the volume-averaged equations and OpenFOAM's
          phase stress, or "mfix" div(tau_g) without eps_g, as MFiX (the paper leaves it open;
          docs/tfm.md measures what it moves).
        type: string
        enum: [volume_averaged, mfix]
        default: volume_averaged
      k_form:
        description: >
          Form of R_diss in the thermal drag (the top-level k_form): "mfix_exa" (the default,
          the full Wylie-Koch-Ladd R0), "sqrt_phi", or "mfix_21_3", the thermal drag of MFiX
          21.3's GTSH build (K = 0, R0 = 1 + 3 sqrt(phi/2) at phi <= 0.1; which build ran the
          paper's TFM is not known; docs/tfm.md).
        type: string
        enum: [mfix_exa, sqrt_phi, mfix_21_3]
        default: mfix_exa
      eps_m:
        description: Lubrication cut-off of R0(phi) in the thermal-drag correction.
        $ref: "#/$defs/eps_m"
      viscosity_model:
        description: OpenFOAM kinetic-theory viscosity (Syamlal carries the inelastic factor of the Garzo-Dufty Enskog solution GTSH builds on).
        type: string
        enum: [Syamlal, Gidaspow, HrenyaSinclair]
        default: Syamlal
      conductivity_model:
        description: OpenFOAM kinetic-theory conductivity of Theta.
        type: string
        enum: [Syamlal, Gidaspow, HrenyaSinclair]
        default: Syamlal
      granular_pressure_model:
        description: OpenFOAM granular pressure (Lun is the GTSH/Enskog equation of state).
        type: string
        enum: [Lun, SyamlalRogersOBrien]
        default: Lun
      radial_model:
        description: OpenFOAM radial distribution at contact (CarnahanStarling is the chi of the HCSt theory).
        type: string
        enum: [CarnahanStarling, LunSavage, SinclairJackson]
        default: CarnahanStarling
      alpha_max:
        description: Packing limit of the solids fraction (alphaMax); friction starts there, so no state reaches it.
        type: number
        minimum: 0.5
        maximum: 0.74
        default: 0.63
      residual_alpha:
        description: openfoam solver - OpenFOAM's residual solids fraction (residualAlpha) below which a phase is treated as absent.
        type: number
        exclusiveMinimum: 0
        maximum: 0.001
        default: 1.0e-6
      n_outer_correctors:
        description: openfoam solver - PIMPLE outer correctors per time step.
        type: integer
        minimum: 1
        default: 1
      n_correctors:
        description: openfoam solver - PIMPLE pressure correctors per outer corrector.
        type: integer
        minimum: 1
        default: 2
      n_alpha_subcycles:
        description: openfoam solver - sub-cycles of the alpha equation per time step.
        type: integer
        minimum: 1
        default: 1
      max_diffusion_number:
        description: >
          gtsh solver - largest dt nu_max/h^2 of its explicit viscous and conduction terms
          (nu_max the largest of (4/3 eta + lambda)/phi, kappa/(1.5 phi) and
          (4/3) mu_g/(rho_g (1 - phi)); 1/6 is the forward-Euler stability bound of a 3D Laplacian).
        type: number
        exclusiveMinimum: 0
        maximum: 0.16
        default: 0.1
      pressure_tolerance:
        description: >
          gtsh solver - mixture-continuity residual at which the gas-pressure solve stops,
          relative to the size of the face volume fluxes.
        type: number
        exclusiveMinimum: 0
        maximum: 1.0e-4
        default: 1.0e-10
      drift_interval:
        description: >
          gtsh solver - interval in t* between removals of the mean solids and gas momentum
          (the paper's flux renormalisation); 0 turns it off.
        type: number
        minimum: 0
        default: 1.0
      neighbour_effect:
        description: >
          gtsh solver - include the Koch-Sangani neighbour-effect source of granular energy
          (proportional to the squared mean slip; zero in a homogeneous state).
        type: boolean
        default: true
      checkpoint_minutes:
        description: >
          gtsh solver - wall-clock minutes between checkpoints (written at output times); an
          interrupted run resumes from the last one.
        type: number
        exclusiveMinimum: 0
        default: 10.0
