"""The constant-tension tether force for REBOUND, compiled: a C function REBOUND calls with no Python in the loop.

REBOUND calls ``sim.additional_forces`` after every gravity evaluation of IAS15 (several per step),
with a pointer to its ``struct reb_simulation``.  A Python callback makes one deployment cost tens
of milliseconds; :func:`tether_force_address` returns the address of a numba ``cfunc`` with the C
signature ``void(struct reb_simulation*)`` that does the same arithmetic in machine code.

The cfunc reads the simulation through the byte offsets of the fields it needs, taken from
rebound's own ctypes mirror of the C structures (``rebound.Simulation``, ``rebound.Particle``), so
they follow the installed REBOUND: ``N`` and ``_particles`` (the particle array) of the simulation,
``x, y, z, ax, ay, az`` of a particle, and the simulation's ``extras`` pointer (free for the user
where REBOUNDx is not loaded), which holds the address of two doubles: the pulls per unit mass on
body A (particle 1) and body B (particle 2).  :func:`attach` sets both on a simulation.
"""

import ctypes

import numpy as np

_FORCE = None


def _layout():
    """Word (8-byte) indices of the fields the cfunc reads, from rebound's ctypes structures."""
    import rebound

    simulation = {name: getattr(rebound.Simulation, name) for name in ("N", "_particles", "extras")}
    particle = {name: getattr(rebound.Particle, name) for name in ("x", "y", "z", "ax", "ay", "az")}
    fields = {**{f"simulation.{k}": v for k, v in simulation.items()},
              **{f"particle.{k}": v for k, v in particle.items()}}
    for name, field in fields.items():
        if field.offset % 8 or field.size != 8:
            raise RuntimeError(f"rebound's {name} is not an aligned 8-byte field (offset {field.offset}, "
                               f"size {field.size}): the compiled tether force cannot read it")
    if ctypes.sizeof(rebound.Particle) % 8:
        raise RuntimeError(f"rebound.Particle is {ctypes.sizeof(rebound.Particle)} bytes, not a multiple of 8")
    words = {name: field.offset // 8 for name, field in fields.items()}
    words["particle.size"] = ctypes.sizeof(rebound.Particle) // 8
    words["simulation.size"] = max(simulation["N"].offset, simulation["_particles"].offset,
                                   simulation["extras"].offset) // 8 + 1
    return words


def _compile():
    from numba import carray, cfunc, types
    from numba.core import cgutils
    from numba.extending import intrinsic

    @intrinsic
    def as_pointer(typingctx, address):
        """The integer ``address`` as a ``void*``."""
        def codegen(context, builder, signature, arguments):
            return builder.inttoptr(arguments[0], cgutils.voidptr_t)

        return types.voidptr(types.int64), codegen

    words = _layout()
    sim_words, n_word, particles_word, extras_word = (words["simulation.size"], words["simulation.N"],
                                                      words["simulation._particles"], words["simulation.extras"])
    size = words["particle.size"]
    x, y, z = words["particle.x"], words["particle.y"], words["particle.z"]
    ax, ay, az = words["particle.ax"], words["particle.ay"], words["particle.az"]

    @cfunc(types.void(types.voidptr), nopython=True)
    def tether(simulation):
        header = carray(simulation, sim_words, dtype=np.int64)
        count = header[n_word]
        particles = carray(as_pointer(header[particles_word]), count * size, dtype=np.float64)
        pulls = carray(as_pointer(header[extras_word]), 2, dtype=np.float64)
        a, b = size, 2 * size  # particles 1 (body A) and 2 (body B); 0 is the Earth
        dx = particles[a + x] - particles[b + x]
        dy = particles[a + y] - particles[b + y]
        dz = particles[a + z] - particles[b + z]
        length = np.sqrt(dx * dx + dy * dy + dz * dz)
        ux, uy, uz = dx / length, dy / length, dz / length
        particles[a + ax] -= pulls[0] * ux
        particles[a + ay] -= pulls[0] * uy
        particles[a + az] -= pulls[0] * uz
        particles[b + ax] += pulls[1] * ux
        particles[b + ay] += pulls[1] * uy
        particles[b + az] += pulls[1] * uz

    return tether


def tether_force_address():
    """Address of the compiled tether force (compiled once per process, about a second)."""
    global _FORCE
    if _FORCE is None:
        _FORCE = _compile()
    return _FORCE.address


def attach(sim, pull_a, pull_b):
    """Make ``sim`` (three particles: the Earth, A, B) pull A towards B by ``pull_a`` and B towards A by
    ``pull_b`` (accelerations) with the compiled force.  The two doubles live on the Python object."""
    if sim.N != 3:
        raise ValueError(f"the tether force needs 3 particles (the Earth, A, B), got {sim.N}")
    pulls = np.array([pull_a, pull_b], dtype=np.float64)
    sim._extras_ref = pulls  # the slot REBOUND keeps for what extras points to: alive as long as sim
    sim.extras = pulls.ctypes.data
    sim.additional_forces = tether_force_address()
