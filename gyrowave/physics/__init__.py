"""The physics: what the harvester is, written once, with no config keys.

``model`` (the parameters, the vector field, the energy), ``memory`` (the radiation memory
states' arithmetic, simulation.radiation = 'state-space'), ``derived`` (each derived
quantity of the parameters, over numpy or jax.numpy: M, h, J, the PTO spring, the coupled
and roll frequencies, the first-order rate, the PTO power, the absorption limit),
``gyroscope`` (the general gyroscopic moment, paper eqs. 1-8) and ``analytic`` (the
closed-form oracles without the gyroscope). Importing the package loads none of them.
"""
