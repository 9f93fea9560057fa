//! How iceoryx2's open-or-create failures of the plant's services read to the user.

use iceoryx2::service::builder::event::{EventOpenError, EventOpenOrCreateError};
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use iceoryx2::service::builder::request_response::{
    RequestResponseOpenError, RequestResponseOpenOrCreateError,
};

/// How an open(-or-create) failure of a service reads to the user.
pub(super) enum Failure {
    /// Settings below the contract's minimums: somebody else created it.
    Foreign,
    /// Another protocol / iceoryx2 version or corrupt shared memory.
    Incompatible,
    /// Anything else.
    Other,
}

pub(super) fn pubsub_failure(e: &PublishSubscribeOpenOrCreateError) -> Failure {
    use PublishSubscribeOpenError as E;
    match e {
        PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(open) => match open {
            E::DoesNotSupportRequestedMinBufferSize
            | E::DoesNotSupportRequestedMinHistorySize
            | E::DoesNotSupportRequestedMinSubscriberBorrowedSamples
            | E::DoesNotSupportRequestedAmountOfPublishers
            | E::DoesNotSupportRequestedAmountOfSubscribers
            | E::DoesNotSupportRequestedAmountOfNodes
            | E::IncompatibleOverflowBehavior
            | E::IncompatibleAttributes => Failure::Foreign,
            E::IncompatibleTypes
            | E::IncompatibleMessagingPattern
            | E::VersionMismatch
            | E::InvalidTypeDefinition
            | E::UnableToAcquireTypeDefinition
            | E::ServiceInCorruptedState
            | E::HangsInCreation => Failure::Incompatible,
            E::Interrupt
            | E::DoesNotExist
            | E::InternalFailure
            | E::InsufficientPermissions
            | E::ExceedsMaxNumberOfNodes
            | E::IsMarkedForDestruction
            | E::UnableToCreateServiceTag => Failure::Other,
        },
        PublishSubscribeOpenOrCreateError::PublishSubscribeCreateError(_)
        | PublishSubscribeOpenOrCreateError::SystemInFlux => Failure::Other,
    }
}

pub(super) fn event_failure(e: &EventOpenOrCreateError) -> Failure {
    match e {
        EventOpenOrCreateError::EventOpenError(
            EventOpenError::DoesNotSupportRequestedAmountOfNotifiers
            | EventOpenError::DoesNotSupportRequestedAmountOfListeners
            | EventOpenError::DoesNotSupportRequestedAmountOfNodes
            | EventOpenError::DoesNotSupportRequestedMaxEventId
            | EventOpenError::IncompatibleAttributes
            | EventOpenError::IncompatibleDeadline
            | EventOpenError::IncompatibleNotifierCreatedEvent
            | EventOpenError::IncompatibleNotifierDroppedEvent
            | EventOpenError::IncompatibleNotifierDeadEvent,
        ) => Failure::Foreign,
        EventOpenOrCreateError::EventOpenError(
            EventOpenError::IncompatibleMessagingPattern
            | EventOpenError::VersionMismatch
            | EventOpenError::ServiceInCorruptedState
            | EventOpenError::HangsInCreation,
        ) => Failure::Incompatible,
        EventOpenOrCreateError::EventOpenError(_)
        | EventOpenOrCreateError::EventCreateError(_)
        | EventOpenOrCreateError::SystemInFlux => Failure::Other,
    }
}

pub(super) fn control_failure(e: &RequestResponseOpenOrCreateError) -> Failure {
    use RequestResponseOpenError as E;
    match e {
        RequestResponseOpenOrCreateError::RequestResponseOpenError(
            E::DoesNotSupportRequestedAmountOfServers
            | E::DoesNotSupportRequestedAmountOfClients
            | E::DoesNotSupportRequestedAmountOfNodes
            | E::DoesNotSupportRequestedAmountOfClientRequestLoans
            | E::DoesNotSupportRequestedAmountOfActiveRequestsPerClient
            | E::DoesNotSupportRequestedResponseBufferSize
            | E::DoesNotSupportRequestedAmountOfBorrowedResponsesPerPendingResponse
            | E::IncompatibleOverflowBehaviorForRequests
            | E::IncompatibleOverflowBehaviorForResponses
            | E::IncompatibleBehaviorForFireAndForgetRequests
            | E::IncompatibleAttributes,
        ) => Failure::Foreign,
        RequestResponseOpenOrCreateError::RequestResponseOpenError(
            E::IncompatibleRequestOrResponseType
            | E::InvalidTypeDefinition
            | E::UnableToAcquireTypeDefinition
            | E::IncompatibleMessagingPattern
            | E::VersionMismatch
            | E::ServiceInCorruptedState
            | E::HangsInCreation,
        ) => Failure::Incompatible,
        RequestResponseOpenOrCreateError::RequestResponseOpenError(_)
        | RequestResponseOpenOrCreateError::RequestResponseCreateError(_)
        | RequestResponseOpenOrCreateError::SystemInFlux => Failure::Other,
    }
}
