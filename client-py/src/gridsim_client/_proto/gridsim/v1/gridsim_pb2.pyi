from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class RewardKind(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    REWARD_KIND_UNSPECIFIED: _ClassVar[RewardKind]
    REWARD_KIND_EQ9: _ClassVar[RewardKind]
    REWARD_KIND_EQ12: _ClassVar[RewardKind]
    REWARD_KIND_EQ14: _ClassVar[RewardKind]
REWARD_KIND_UNSPECIFIED: RewardKind
REWARD_KIND_EQ9: RewardKind
REWARD_KIND_EQ12: RewardKind
REWARD_KIND_EQ14: RewardKind

class ListCasesRequest(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class ListCasesResponse(_message.Message):
    __slots__ = ("cases", "sessions", "max_sessions", "snapshots", "max_snapshots", "snapshot_memory_bytes", "threads")
    CASES_FIELD_NUMBER: _ClassVar[int]
    SESSIONS_FIELD_NUMBER: _ClassVar[int]
    MAX_SESSIONS_FIELD_NUMBER: _ClassVar[int]
    SNAPSHOTS_FIELD_NUMBER: _ClassVar[int]
    MAX_SNAPSHOTS_FIELD_NUMBER: _ClassVar[int]
    SNAPSHOT_MEMORY_BYTES_FIELD_NUMBER: _ClassVar[int]
    THREADS_FIELD_NUMBER: _ClassVar[int]
    cases: _containers.RepeatedCompositeFieldContainer[CaseInfo]
    sessions: int
    max_sessions: int
    snapshots: int
    max_snapshots: int
    snapshot_memory_bytes: int
    threads: int
    def __init__(self, cases: _Optional[_Iterable[_Union[CaseInfo, _Mapping]]] = ..., sessions: _Optional[int] = ..., max_sessions: _Optional[int] = ..., snapshots: _Optional[int] = ..., max_snapshots: _Optional[int] = ..., snapshot_memory_bytes: _Optional[int] = ..., threads: _Optional[int] = ...) -> None: ...

class CaseInfo(_message.Message):
    __slots__ = ("name", "source", "available", "unavailable_reason", "n_buses", "n_generators", "n_actions", "observation_size", "observation_labels", "action_bounds", "default_scenario", "presets")
    NAME_FIELD_NUMBER: _ClassVar[int]
    SOURCE_FIELD_NUMBER: _ClassVar[int]
    AVAILABLE_FIELD_NUMBER: _ClassVar[int]
    UNAVAILABLE_REASON_FIELD_NUMBER: _ClassVar[int]
    N_BUSES_FIELD_NUMBER: _ClassVar[int]
    N_GENERATORS_FIELD_NUMBER: _ClassVar[int]
    N_ACTIONS_FIELD_NUMBER: _ClassVar[int]
    OBSERVATION_SIZE_FIELD_NUMBER: _ClassVar[int]
    OBSERVATION_LABELS_FIELD_NUMBER: _ClassVar[int]
    ACTION_BOUNDS_FIELD_NUMBER: _ClassVar[int]
    DEFAULT_SCENARIO_FIELD_NUMBER: _ClassVar[int]
    PRESETS_FIELD_NUMBER: _ClassVar[int]
    name: str
    source: str
    available: bool
    unavailable_reason: str
    n_buses: int
    n_generators: int
    n_actions: int
    observation_size: int
    observation_labels: _containers.RepeatedScalarFieldContainer[str]
    action_bounds: _containers.RepeatedCompositeFieldContainer[ControlledGenerator]
    default_scenario: Scenario
    presets: _containers.RepeatedScalarFieldContainer[str]
    def __init__(self, name: _Optional[str] = ..., source: _Optional[str] = ..., available: _Optional[bool] = ..., unavailable_reason: _Optional[str] = ..., n_buses: _Optional[int] = ..., n_generators: _Optional[int] = ..., n_actions: _Optional[int] = ..., observation_size: _Optional[int] = ..., observation_labels: _Optional[_Iterable[str]] = ..., action_bounds: _Optional[_Iterable[_Union[ControlledGenerator, _Mapping]]] = ..., default_scenario: _Optional[_Union[Scenario, _Mapping]] = ..., presets: _Optional[_Iterable[str]] = ...) -> None: ...

class ControlledGenerator(_message.Message):
    __slots__ = ("bus", "id", "vref_min", "vref_max", "initial_vref")
    BUS_FIELD_NUMBER: _ClassVar[int]
    ID_FIELD_NUMBER: _ClassVar[int]
    VREF_MIN_FIELD_NUMBER: _ClassVar[int]
    VREF_MAX_FIELD_NUMBER: _ClassVar[int]
    INITIAL_VREF_FIELD_NUMBER: _ClassVar[int]
    bus: int
    id: str
    vref_min: float
    vref_max: float
    initial_vref: float
    def __init__(self, bus: _Optional[int] = ..., id: _Optional[str] = ..., vref_min: _Optional[float] = ..., vref_max: _Optional[float] = ..., initial_vref: _Optional[float] = ...) -> None: ...

class Scenario(_message.Message):
    __slots__ = ("agent_step_s", "warmup_s", "max_steps", "integration_step_s", "load_model", "monitored_buses", "controlled_generators", "observation_history_s", "disturbance", "angle_limit_deg")
    AGENT_STEP_S_FIELD_NUMBER: _ClassVar[int]
    WARMUP_S_FIELD_NUMBER: _ClassVar[int]
    MAX_STEPS_FIELD_NUMBER: _ClassVar[int]
    INTEGRATION_STEP_S_FIELD_NUMBER: _ClassVar[int]
    LOAD_MODEL_FIELD_NUMBER: _ClassVar[int]
    MONITORED_BUSES_FIELD_NUMBER: _ClassVar[int]
    CONTROLLED_GENERATORS_FIELD_NUMBER: _ClassVar[int]
    OBSERVATION_HISTORY_S_FIELD_NUMBER: _ClassVar[int]
    DISTURBANCE_FIELD_NUMBER: _ClassVar[int]
    ANGLE_LIMIT_DEG_FIELD_NUMBER: _ClassVar[int]
    agent_step_s: float
    warmup_s: float
    max_steps: int
    integration_step_s: float
    load_model: str
    monitored_buses: _containers.RepeatedScalarFieldContainer[int]
    controlled_generators: _containers.RepeatedCompositeFieldContainer[ControlledGenerator]
    observation_history_s: float
    disturbance: Disturbance
    angle_limit_deg: float
    def __init__(self, agent_step_s: _Optional[float] = ..., warmup_s: _Optional[float] = ..., max_steps: _Optional[int] = ..., integration_step_s: _Optional[float] = ..., load_model: _Optional[str] = ..., monitored_buses: _Optional[_Iterable[int]] = ..., controlled_generators: _Optional[_Iterable[_Union[ControlledGenerator, _Mapping]]] = ..., observation_history_s: _Optional[float] = ..., disturbance: _Optional[_Union[Disturbance, _Mapping]] = ..., angle_limit_deg: _Optional[float] = ...) -> None: ...

class Disturbance(_message.Message):
    __slots__ = ("none", "random_load_step", "schedule", "bus_fault", "branch_trip", "generator_trip", "random_contingency")
    NONE_FIELD_NUMBER: _ClassVar[int]
    RANDOM_LOAD_STEP_FIELD_NUMBER: _ClassVar[int]
    SCHEDULE_FIELD_NUMBER: _ClassVar[int]
    BUS_FAULT_FIELD_NUMBER: _ClassVar[int]
    BRANCH_TRIP_FIELD_NUMBER: _ClassVar[int]
    GENERATOR_TRIP_FIELD_NUMBER: _ClassVar[int]
    RANDOM_CONTINGENCY_FIELD_NUMBER: _ClassVar[int]
    none: NoDisturbance
    random_load_step: RandomLoadStep
    schedule: LoadSchedule
    bus_fault: BusFault
    branch_trip: BranchTrip
    generator_trip: GeneratorTrip
    random_contingency: RandomContingency
    def __init__(self, none: _Optional[_Union[NoDisturbance, _Mapping]] = ..., random_load_step: _Optional[_Union[RandomLoadStep, _Mapping]] = ..., schedule: _Optional[_Union[LoadSchedule, _Mapping]] = ..., bus_fault: _Optional[_Union[BusFault, _Mapping]] = ..., branch_trip: _Optional[_Union[BranchTrip, _Mapping]] = ..., generator_trip: _Optional[_Union[GeneratorTrip, _Mapping]] = ..., random_contingency: _Optional[_Union[RandomContingency, _Mapping]] = ...) -> None: ...

class BranchRef(_message.Message):
    __slots__ = ("from_bus", "to_bus", "circuit")
    FROM_BUS_FIELD_NUMBER: _ClassVar[int]
    TO_BUS_FIELD_NUMBER: _ClassVar[int]
    CIRCUIT_FIELD_NUMBER: _ClassVar[int]
    from_bus: int
    to_bus: int
    circuit: str
    def __init__(self, from_bus: _Optional[int] = ..., to_bus: _Optional[int] = ..., circuit: _Optional[str] = ...) -> None: ...

class BusFault(_message.Message):
    __slots__ = ("bus", "time_s", "clearing_time_s", "r_pu", "x_pu", "trip_branch")
    BUS_FIELD_NUMBER: _ClassVar[int]
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    CLEARING_TIME_S_FIELD_NUMBER: _ClassVar[int]
    R_PU_FIELD_NUMBER: _ClassVar[int]
    X_PU_FIELD_NUMBER: _ClassVar[int]
    TRIP_BRANCH_FIELD_NUMBER: _ClassVar[int]
    bus: int
    time_s: float
    clearing_time_s: float
    r_pu: float
    x_pu: float
    trip_branch: BranchRef
    def __init__(self, bus: _Optional[int] = ..., time_s: _Optional[float] = ..., clearing_time_s: _Optional[float] = ..., r_pu: _Optional[float] = ..., x_pu: _Optional[float] = ..., trip_branch: _Optional[_Union[BranchRef, _Mapping]] = ...) -> None: ...

class BranchTrip(_message.Message):
    __slots__ = ("from_bus", "to_bus", "circuit", "time_s")
    FROM_BUS_FIELD_NUMBER: _ClassVar[int]
    TO_BUS_FIELD_NUMBER: _ClassVar[int]
    CIRCUIT_FIELD_NUMBER: _ClassVar[int]
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    from_bus: int
    to_bus: int
    circuit: str
    time_s: float
    def __init__(self, from_bus: _Optional[int] = ..., to_bus: _Optional[int] = ..., circuit: _Optional[str] = ..., time_s: _Optional[float] = ...) -> None: ...

class GeneratorTrip(_message.Message):
    __slots__ = ("bus", "id", "time_s")
    BUS_FIELD_NUMBER: _ClassVar[int]
    ID_FIELD_NUMBER: _ClassVar[int]
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    bus: int
    id: str
    time_s: float
    def __init__(self, bus: _Optional[int] = ..., id: _Optional[str] = ..., time_s: _Optional[float] = ...) -> None: ...

class RandomContingency(_message.Message):
    __slots__ = ("contingencies", "weights")
    CONTINGENCIES_FIELD_NUMBER: _ClassVar[int]
    WEIGHTS_FIELD_NUMBER: _ClassVar[int]
    contingencies: _containers.RepeatedCompositeFieldContainer[Contingency]
    weights: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, contingencies: _Optional[_Iterable[_Union[Contingency, _Mapping]]] = ..., weights: _Optional[_Iterable[float]] = ...) -> None: ...

class Contingency(_message.Message):
    __slots__ = ("bus_fault", "branch_trip", "generator_trip")
    BUS_FAULT_FIELD_NUMBER: _ClassVar[int]
    BRANCH_TRIP_FIELD_NUMBER: _ClassVar[int]
    GENERATOR_TRIP_FIELD_NUMBER: _ClassVar[int]
    bus_fault: BusFault
    branch_trip: BranchTrip
    generator_trip: GeneratorTrip
    def __init__(self, bus_fault: _Optional[_Union[BusFault, _Mapping]] = ..., branch_trip: _Optional[_Union[BranchTrip, _Mapping]] = ..., generator_trip: _Optional[_Union[GeneratorTrip, _Mapping]] = ...) -> None: ...

class DisturbanceEvent(_message.Message):
    __slots__ = ("time_s", "kind", "bus", "id", "from_bus", "to_bus", "circuit", "delta_p_mw", "delta_q_mvar", "r_pu", "x_pu")
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    KIND_FIELD_NUMBER: _ClassVar[int]
    BUS_FIELD_NUMBER: _ClassVar[int]
    ID_FIELD_NUMBER: _ClassVar[int]
    FROM_BUS_FIELD_NUMBER: _ClassVar[int]
    TO_BUS_FIELD_NUMBER: _ClassVar[int]
    CIRCUIT_FIELD_NUMBER: _ClassVar[int]
    DELTA_P_MW_FIELD_NUMBER: _ClassVar[int]
    DELTA_Q_MVAR_FIELD_NUMBER: _ClassVar[int]
    R_PU_FIELD_NUMBER: _ClassVar[int]
    X_PU_FIELD_NUMBER: _ClassVar[int]
    time_s: float
    kind: str
    bus: int
    id: str
    from_bus: int
    to_bus: int
    circuit: str
    delta_p_mw: float
    delta_q_mvar: float
    r_pu: float
    x_pu: float
    def __init__(self, time_s: _Optional[float] = ..., kind: _Optional[str] = ..., bus: _Optional[int] = ..., id: _Optional[str] = ..., from_bus: _Optional[int] = ..., to_bus: _Optional[int] = ..., circuit: _Optional[str] = ..., delta_p_mw: _Optional[float] = ..., delta_q_mvar: _Optional[float] = ..., r_pu: _Optional[float] = ..., x_pu: _Optional[float] = ...) -> None: ...

class NoDisturbance(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class RandomLoadStep(_message.Message):
    __slots__ = ("buses", "bus", "time_s")
    BUSES_FIELD_NUMBER: _ClassVar[int]
    BUS_FIELD_NUMBER: _ClassVar[int]
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    buses: _containers.RepeatedCompositeFieldContainer[LoadStepRange]
    bus: int
    time_s: float
    def __init__(self, buses: _Optional[_Iterable[_Union[LoadStepRange, _Mapping]]] = ..., bus: _Optional[int] = ..., time_s: _Optional[float] = ...) -> None: ...

class LoadStepRange(_message.Message):
    __slots__ = ("bus", "min_mvar", "max_mvar")
    BUS_FIELD_NUMBER: _ClassVar[int]
    MIN_MVAR_FIELD_NUMBER: _ClassVar[int]
    MAX_MVAR_FIELD_NUMBER: _ClassVar[int]
    bus: int
    min_mvar: float
    max_mvar: float
    def __init__(self, bus: _Optional[int] = ..., min_mvar: _Optional[float] = ..., max_mvar: _Optional[float] = ...) -> None: ...

class LoadSchedule(_message.Message):
    __slots__ = ("changes",)
    CHANGES_FIELD_NUMBER: _ClassVar[int]
    changes: _containers.RepeatedCompositeFieldContainer[LoadChange]
    def __init__(self, changes: _Optional[_Iterable[_Union[LoadChange, _Mapping]]] = ...) -> None: ...

class LoadChange(_message.Message):
    __slots__ = ("time_s", "bus", "delta_p_mw", "delta_q_mvar")
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    BUS_FIELD_NUMBER: _ClassVar[int]
    DELTA_P_MW_FIELD_NUMBER: _ClassVar[int]
    DELTA_Q_MVAR_FIELD_NUMBER: _ClassVar[int]
    time_s: float
    bus: int
    delta_p_mw: float
    delta_q_mvar: float
    def __init__(self, time_s: _Optional[float] = ..., bus: _Optional[int] = ..., delta_p_mw: _Optional[float] = ..., delta_q_mvar: _Optional[float] = ...) -> None: ...

class RewardConfig(_message.Message):
    __slots__ = ("kind", "vref_pu", "c1", "c2", "c3", "c4", "window_s", "divergence_penalty")
    KIND_FIELD_NUMBER: _ClassVar[int]
    VREF_PU_FIELD_NUMBER: _ClassVar[int]
    C1_FIELD_NUMBER: _ClassVar[int]
    C2_FIELD_NUMBER: _ClassVar[int]
    C3_FIELD_NUMBER: _ClassVar[int]
    C4_FIELD_NUMBER: _ClassVar[int]
    WINDOW_S_FIELD_NUMBER: _ClassVar[int]
    DIVERGENCE_PENALTY_FIELD_NUMBER: _ClassVar[int]
    kind: RewardKind
    vref_pu: float
    c1: float
    c2: float
    c3: float
    c4: float
    window_s: float
    divergence_penalty: float
    def __init__(self, kind: _Optional[_Union[RewardKind, str]] = ..., vref_pu: _Optional[float] = ..., c1: _Optional[float] = ..., c2: _Optional[float] = ..., c3: _Optional[float] = ..., c4: _Optional[float] = ..., window_s: _Optional[float] = ..., divergence_penalty: _Optional[float] = ...) -> None: ...

class ResetRequest(_message.Message):
    __slots__ = ("case", "seed", "session_id", "preset", "scenario", "reward", "snapshot_id")
    CASE_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    PRESET_FIELD_NUMBER: _ClassVar[int]
    SCENARIO_FIELD_NUMBER: _ClassVar[int]
    REWARD_FIELD_NUMBER: _ClassVar[int]
    SNAPSHOT_ID_FIELD_NUMBER: _ClassVar[int]
    case: str
    seed: int
    session_id: str
    preset: str
    scenario: Scenario
    reward: RewardConfig
    snapshot_id: str
    def __init__(self, case: _Optional[str] = ..., seed: _Optional[int] = ..., session_id: _Optional[str] = ..., preset: _Optional[str] = ..., scenario: _Optional[_Union[Scenario, _Mapping]] = ..., reward: _Optional[_Union[RewardConfig, _Mapping]] = ..., snapshot_id: _Optional[str] = ...) -> None: ...

class ResetResponse(_message.Message):
    __slots__ = ("session_id", "observation", "scenario", "reward", "disturbances", "action_bounds", "observation_labels", "terminated", "termination_reason", "wall_ms", "events")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    OBSERVATION_FIELD_NUMBER: _ClassVar[int]
    SCENARIO_FIELD_NUMBER: _ClassVar[int]
    REWARD_FIELD_NUMBER: _ClassVar[int]
    DISTURBANCES_FIELD_NUMBER: _ClassVar[int]
    ACTION_BOUNDS_FIELD_NUMBER: _ClassVar[int]
    OBSERVATION_LABELS_FIELD_NUMBER: _ClassVar[int]
    TERMINATED_FIELD_NUMBER: _ClassVar[int]
    TERMINATION_REASON_FIELD_NUMBER: _ClassVar[int]
    WALL_MS_FIELD_NUMBER: _ClassVar[int]
    EVENTS_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    observation: Observation
    scenario: Scenario
    reward: RewardConfig
    disturbances: _containers.RepeatedCompositeFieldContainer[LoadChange]
    action_bounds: _containers.RepeatedCompositeFieldContainer[ControlledGenerator]
    observation_labels: _containers.RepeatedScalarFieldContainer[str]
    terminated: bool
    termination_reason: str
    wall_ms: float
    events: _containers.RepeatedCompositeFieldContainer[DisturbanceEvent]
    def __init__(self, session_id: _Optional[str] = ..., observation: _Optional[_Union[Observation, _Mapping]] = ..., scenario: _Optional[_Union[Scenario, _Mapping]] = ..., reward: _Optional[_Union[RewardConfig, _Mapping]] = ..., disturbances: _Optional[_Iterable[_Union[LoadChange, _Mapping]]] = ..., action_bounds: _Optional[_Iterable[_Union[ControlledGenerator, _Mapping]]] = ..., observation_labels: _Optional[_Iterable[str]] = ..., terminated: _Optional[bool] = ..., termination_reason: _Optional[str] = ..., wall_ms: _Optional[float] = ..., events: _Optional[_Iterable[_Union[DisturbanceEvent, _Mapping]]] = ...) -> None: ...

class StepRequest(_message.Message):
    __slots__ = ("session_id", "action")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    ACTION_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    action: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, session_id: _Optional[str] = ..., action: _Optional[_Iterable[float]] = ...) -> None: ...

class StepResponse(_message.Message):
    __slots__ = ("observation", "reward", "terminated", "truncated", "info")
    OBSERVATION_FIELD_NUMBER: _ClassVar[int]
    REWARD_FIELD_NUMBER: _ClassVar[int]
    TERMINATED_FIELD_NUMBER: _ClassVar[int]
    TRUNCATED_FIELD_NUMBER: _ClassVar[int]
    INFO_FIELD_NUMBER: _ClassVar[int]
    observation: Observation
    reward: float
    terminated: bool
    truncated: bool
    info: StepInfo
    def __init__(self, observation: _Optional[_Union[Observation, _Mapping]] = ..., reward: _Optional[float] = ..., terminated: _Optional[bool] = ..., truncated: _Optional[bool] = ..., info: _Optional[_Union[StepInfo, _Mapping]] = ...) -> None: ...

class StepInfo(_message.Message):
    __slots__ = ("time_s", "step", "reward_components", "applied_action", "action_clipped", "termination_reason", "integration_steps", "network_solutions", "wall_ms")
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    STEP_FIELD_NUMBER: _ClassVar[int]
    REWARD_COMPONENTS_FIELD_NUMBER: _ClassVar[int]
    APPLIED_ACTION_FIELD_NUMBER: _ClassVar[int]
    ACTION_CLIPPED_FIELD_NUMBER: _ClassVar[int]
    TERMINATION_REASON_FIELD_NUMBER: _ClassVar[int]
    INTEGRATION_STEPS_FIELD_NUMBER: _ClassVar[int]
    NETWORK_SOLUTIONS_FIELD_NUMBER: _ClassVar[int]
    WALL_MS_FIELD_NUMBER: _ClassVar[int]
    time_s: float
    step: int
    reward_components: RewardComponents
    applied_action: _containers.RepeatedScalarFieldContainer[float]
    action_clipped: bool
    termination_reason: str
    integration_steps: int
    network_solutions: int
    wall_ms: float
    def __init__(self, time_s: _Optional[float] = ..., step: _Optional[int] = ..., reward_components: _Optional[_Union[RewardComponents, _Mapping]] = ..., applied_action: _Optional[_Iterable[float]] = ..., action_clipped: _Optional[bool] = ..., termination_reason: _Optional[str] = ..., integration_steps: _Optional[int] = ..., network_solutions: _Optional[int] = ..., wall_ms: _Optional[float] = ...) -> None: ...

class RewardComponents(_message.Message):
    __slots__ = ("voltage", "action", "window_voltage", "window_rate", "divergence")
    VOLTAGE_FIELD_NUMBER: _ClassVar[int]
    ACTION_FIELD_NUMBER: _ClassVar[int]
    WINDOW_VOLTAGE_FIELD_NUMBER: _ClassVar[int]
    WINDOW_RATE_FIELD_NUMBER: _ClassVar[int]
    DIVERGENCE_FIELD_NUMBER: _ClassVar[int]
    voltage: float
    action: float
    window_voltage: float
    window_rate: float
    divergence: float
    def __init__(self, voltage: _Optional[float] = ..., action: _Optional[float] = ..., window_voltage: _Optional[float] = ..., window_rate: _Optional[float] = ..., divergence: _Optional[float] = ...) -> None: ...

class Observation(_message.Message):
    __slots__ = ("values", "time_s", "step")
    VALUES_FIELD_NUMBER: _ClassVar[int]
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    STEP_FIELD_NUMBER: _ClassVar[int]
    values: _containers.RepeatedScalarFieldContainer[float]
    time_s: float
    step: int
    def __init__(self, values: _Optional[_Iterable[float]] = ..., time_s: _Optional[float] = ..., step: _Optional[int] = ...) -> None: ...

class ObserveRequest(_message.Message):
    __slots__ = ("session_id",)
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    def __init__(self, session_id: _Optional[str] = ...) -> None: ...

class ObserveResponse(_message.Message):
    __slots__ = ("observation", "bus_voltages", "machines", "time_s", "step", "done", "terminated", "case")
    OBSERVATION_FIELD_NUMBER: _ClassVar[int]
    BUS_VOLTAGES_FIELD_NUMBER: _ClassVar[int]
    MACHINES_FIELD_NUMBER: _ClassVar[int]
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    STEP_FIELD_NUMBER: _ClassVar[int]
    DONE_FIELD_NUMBER: _ClassVar[int]
    TERMINATED_FIELD_NUMBER: _ClassVar[int]
    CASE_FIELD_NUMBER: _ClassVar[int]
    observation: Observation
    bus_voltages: _containers.RepeatedCompositeFieldContainer[BusVoltage]
    machines: _containers.RepeatedCompositeFieldContainer[MachineState]
    time_s: float
    step: int
    done: bool
    terminated: bool
    case: str
    def __init__(self, observation: _Optional[_Union[Observation, _Mapping]] = ..., bus_voltages: _Optional[_Iterable[_Union[BusVoltage, _Mapping]]] = ..., machines: _Optional[_Iterable[_Union[MachineState, _Mapping]]] = ..., time_s: _Optional[float] = ..., step: _Optional[int] = ..., done: _Optional[bool] = ..., terminated: _Optional[bool] = ..., case: _Optional[str] = ...) -> None: ...

class BusVoltage(_message.Message):
    __slots__ = ("bus", "vm_pu", "va_deg")
    BUS_FIELD_NUMBER: _ClassVar[int]
    VM_PU_FIELD_NUMBER: _ClassVar[int]
    VA_DEG_FIELD_NUMBER: _ClassVar[int]
    bus: int
    vm_pu: float
    va_deg: float
    def __init__(self, bus: _Optional[int] = ..., vm_pu: _Optional[float] = ..., va_deg: _Optional[float] = ...) -> None: ...

class MachineState(_message.Message):
    __slots__ = ("bus", "id", "p_mw", "q_mvar", "efd_pu", "speed_dev_pu", "angle_deg", "pmech_mw", "vref_pu", "pref_pu")
    BUS_FIELD_NUMBER: _ClassVar[int]
    ID_FIELD_NUMBER: _ClassVar[int]
    P_MW_FIELD_NUMBER: _ClassVar[int]
    Q_MVAR_FIELD_NUMBER: _ClassVar[int]
    EFD_PU_FIELD_NUMBER: _ClassVar[int]
    SPEED_DEV_PU_FIELD_NUMBER: _ClassVar[int]
    ANGLE_DEG_FIELD_NUMBER: _ClassVar[int]
    PMECH_MW_FIELD_NUMBER: _ClassVar[int]
    VREF_PU_FIELD_NUMBER: _ClassVar[int]
    PREF_PU_FIELD_NUMBER: _ClassVar[int]
    bus: int
    id: str
    p_mw: float
    q_mvar: float
    efd_pu: float
    speed_dev_pu: float
    angle_deg: float
    pmech_mw: float
    vref_pu: float
    pref_pu: float
    def __init__(self, bus: _Optional[int] = ..., id: _Optional[str] = ..., p_mw: _Optional[float] = ..., q_mvar: _Optional[float] = ..., efd_pu: _Optional[float] = ..., speed_dev_pu: _Optional[float] = ..., angle_deg: _Optional[float] = ..., pmech_mw: _Optional[float] = ..., vref_pu: _Optional[float] = ..., pref_pu: _Optional[float] = ...) -> None: ...

class CloseSessionRequest(_message.Message):
    __slots__ = ("session_id",)
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    def __init__(self, session_id: _Optional[str] = ...) -> None: ...

class CloseSessionResponse(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class StepBatchRequest(_message.Message):
    __slots__ = ("steps",)
    STEPS_FIELD_NUMBER: _ClassVar[int]
    steps: _containers.RepeatedCompositeFieldContainer[StepRequest]
    def __init__(self, steps: _Optional[_Iterable[_Union[StepRequest, _Mapping]]] = ...) -> None: ...

class StepBatchResponse(_message.Message):
    __slots__ = ("results",)
    RESULTS_FIELD_NUMBER: _ClassVar[int]
    results: _containers.RepeatedCompositeFieldContainer[StepBatchResult]
    def __init__(self, results: _Optional[_Iterable[_Union[StepBatchResult, _Mapping]]] = ...) -> None: ...

class StepBatchResult(_message.Message):
    __slots__ = ("response", "code", "message")
    RESPONSE_FIELD_NUMBER: _ClassVar[int]
    CODE_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    response: StepResponse
    code: int
    message: str
    def __init__(self, response: _Optional[_Union[StepResponse, _Mapping]] = ..., code: _Optional[int] = ..., message: _Optional[str] = ...) -> None: ...

class SnapshotRequest(_message.Message):
    __slots__ = ("session_id",)
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    def __init__(self, session_id: _Optional[str] = ...) -> None: ...

class SnapshotResponse(_message.Message):
    __slots__ = ("snapshot_id", "time_s", "step", "memory_bytes")
    SNAPSHOT_ID_FIELD_NUMBER: _ClassVar[int]
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    STEP_FIELD_NUMBER: _ClassVar[int]
    MEMORY_BYTES_FIELD_NUMBER: _ClassVar[int]
    snapshot_id: str
    time_s: float
    step: int
    memory_bytes: int
    def __init__(self, snapshot_id: _Optional[str] = ..., time_s: _Optional[float] = ..., step: _Optional[int] = ..., memory_bytes: _Optional[int] = ...) -> None: ...

class DeleteSnapshotRequest(_message.Message):
    __slots__ = ("snapshot_id",)
    SNAPSHOT_ID_FIELD_NUMBER: _ClassVar[int]
    snapshot_id: str
    def __init__(self, snapshot_id: _Optional[str] = ...) -> None: ...

class DeleteSnapshotResponse(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...
