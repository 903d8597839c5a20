"""Foot contact forces and flags from the plant's contact results."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import GeometryId
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import BasicVector, Context, InputPort, LeafSystem, OutputPort, ValueProducer

from paloco_drake.models.go1 import constants


class FootContactSensor(LeafSystem):
    """Per foot, the magnitude of the contact force on the foot sphere and a contact flag.

    Both outputs read one cache entry, |F| per foot, computed once per contact results (its only prerequisite is
    the contact_results input): a Diagram that reads both ports, or one port several times at an instant, walks
    the plant's point-pair contacts in Python once.

    .. pydrake_system::
        name: FootContactSensor
        input_ports:
        - contact_results     # the plant's ContactResults
        output_ports:
        - foot_force          # N, |F| on each foot, leg order
        - foot_contact        # 1.0 where |F| > threshold, leg order
    """

    def __init__(self, foot_geometry_ids: tuple[GeometryId, ...], threshold: float = 1.0):
        super().__init__()
        self._foot_index = {geometry_id: k for k, geometry_id in enumerate(foot_geometry_ids)}
        self._threshold = float(threshold)
        self._contact_results = self.DeclareAbstractInputPort("contact_results", AbstractValue.Make(ContactResults()))
        model = AbstractValue.Make(BasicVector(constants.NUM_LEGS))
        self._foot_force_cache = self.DeclareCacheEntry(
            description="foot_force_magnitudes",
            value_producer=ValueProducer(allocate=model.Clone, calc=self._calc_foot_force_cache),
            prerequisites_of_calc={self.input_port_ticket(self._contact_results.get_index())},
        )
        prerequisites = {self._foot_force_cache.ticket()}
        self._foot_force = self.DeclareVectorOutputPort(
            "foot_force", constants.NUM_LEGS, self._calc_force, prerequisites_of_calc=prerequisites
        )
        self._foot_contact = self.DeclareVectorOutputPort(
            "foot_contact", constants.NUM_LEGS, self._calc_contact, prerequisites_of_calc=prerequisites
        )

    def get_contact_results_input_port(self) -> InputPort:
        return self._contact_results

    def get_foot_force_output_port(self) -> OutputPort:
        return self._foot_force

    def get_foot_contact_output_port(self) -> OutputPort:
        return self._foot_contact

    def foot_forces(self, context: Context) -> np.ndarray:
        """N; |F| on each foot (leg order), the cached value."""
        return self._foot_force_cache.Eval(context).get_value().copy()

    def _sum_foot_forces(self, context: Context) -> np.ndarray:
        results: ContactResults = self._contact_results.Eval(context)
        forces = np.zeros((constants.NUM_LEGS, 3))
        foot_index = self._foot_index
        contact_info = results.point_pair_contact_info
        for i in range(results.num_point_pair_contacts()):
            info = contact_info(i)
            pair = info.point_pair()
            foot_A, foot_B = foot_index.get(pair.id_A), foot_index.get(pair.id_B)
            if foot_A is None and foot_B is None:
                continue  # e.g. a calf or the trunk on the ground: skip reading its force
            # contact_force() is the force on body B, so a foot that is geometry A feels its negative.
            force = info.contact_force()
            if foot_A is not None:
                forces[foot_A] -= force
            if foot_B is not None:
                forces[foot_B] += force
        return np.sqrt(np.einsum("ij,ij->i", forces, forces))

    def _calc_foot_force_cache(self, context: Context, value: AbstractValue) -> None:
        value.get_mutable_value().SetFromVector(self._sum_foot_forces(context))

    def _calc_force(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._foot_force_cache.Eval(context).get_value())

    def _calc_contact(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector((self._foot_force_cache.Eval(context).get_value() > self._threshold).astype(float))
