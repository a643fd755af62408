//! Why one of the cell's nodes or services could not be opened, keeping iceoryx2's typed
//! error as the source, and what the operator does about it.

use iceoryx2::node::NodeCreationFailure;
use iceoryx2::prelude::SemanticStringError;
use iceoryx2::service::builder::event::{
    EventCreateError as EventCreate, EventOpenError as EventOpen, EventOpenOrCreateError,
};
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeCreateError as CreateError, PublishSubscribeOpenError as OpenErr,
    PublishSubscribeOpenOrCreateError,
};
use iceoryx2::service::service_name::ServiceNameError;

/// Failure to open one of the cell's services (or to create the process's node).
#[derive(Debug)]
pub enum OpenError {
    /// `<prefix>/<suffix>` is no valid service name.
    ServiceName {
        prefix: String,
        service: String,
        source: ServiceNameError,
    },
    /// `<prefix>/<role>` is no valid node name.
    NodeName {
        prefix: String,
        node: String,
        source: SemanticStringError,
    },
    Node {
        prefix: String,
        node: String,
        source: NodeCreationFailure,
    },
    Topic {
        prefix: String,
        service: String,
        source: PublishSubscribeOpenOrCreateError,
    },
    Wakeup {
        prefix: String,
        service: String,
        source: EventOpenOrCreateError,
    },
}

/// What the operator can do, read from iceoryx2's error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Remedy {
    /// The resources are another user's (the cell's files are owner-only).
    OtherUser,
    /// A cell of another build (message contract, QoS) runs on the prefix.
    OtherCell,
    /// A crashed cell left broken resources behind.
    StaleResources,
    /// Anything else: iceoryx2's own words are all there is.
    None,
}

fn topic_remedy(e: &PublishSubscribeOpenOrCreateError) -> Remedy {
    use PublishSubscribeOpenOrCreateError::*;
    match e {
        PublishSubscribeOpenError(OpenErr::InsufficientPermissions)
        | PublishSubscribeCreateError(CreateError::InsufficientPermissions) => Remedy::OtherUser,
        PublishSubscribeOpenError(
            OpenErr::IncompatibleTypes
            | OpenErr::IncompatibleMessagingPattern
            | OpenErr::IncompatibleAttributes
            | OpenErr::IncompatibleOverflowBehavior
            | OpenErr::DoesNotSupportRequestedMinBufferSize
            | OpenErr::DoesNotSupportRequestedMinHistorySize
            | OpenErr::DoesNotSupportRequestedMinSubscriberBorrowedSamples
            | OpenErr::DoesNotSupportRequestedAmountOfPublishers
            | OpenErr::DoesNotSupportRequestedAmountOfSubscribers
            | OpenErr::DoesNotSupportRequestedAmountOfNodes
            | OpenErr::VersionMismatch,
        ) => Remedy::OtherCell,
        PublishSubscribeOpenError(OpenErr::ServiceInCorruptedState | OpenErr::HangsInCreation)
        | PublishSubscribeCreateError(CreateError::ServiceInCorruptedState | CreateError::HangsInCreation) => {
            Remedy::StaleResources
        }
        _ => Remedy::None,
    }
}

fn wakeup_remedy(e: &EventOpenOrCreateError) -> Remedy {
    use EventOpenOrCreateError::*;
    match e {
        EventOpenError(EventOpen::InsufficientPermissions)
        | EventCreateError(EventCreate::InsufficientPermissions) => Remedy::OtherUser,
        EventOpenError(
            EventOpen::IncompatibleMessagingPattern
            | EventOpen::IncompatibleAttributes
            | EventOpen::IncompatibleDeadline
            | EventOpen::IncompatibleNotifierCreatedEvent
            | EventOpen::IncompatibleNotifierDroppedEvent
            | EventOpen::IncompatibleNotifierDeadEvent
            | EventOpen::DoesNotSupportRequestedAmountOfNotifiers
            | EventOpen::DoesNotSupportRequestedAmountOfListeners
            | EventOpen::DoesNotSupportRequestedMaxEventId
            | EventOpen::DoesNotSupportRequestedAmountOfNodes
            | EventOpen::VersionMismatch,
        ) => Remedy::OtherCell,
        EventOpenError(EventOpen::ServiceInCorruptedState | EventOpen::HangsInCreation)
        | EventCreateError(EventCreate::ServiceInCorruptedState) => Remedy::StaleResources,
        _ => Remedy::None,
    }
}

impl OpenError {
    fn remedy(&self) -> Remedy {
        match self {
            OpenError::Topic { source, .. } => topic_remedy(source),
            OpenError::Wakeup { source, .. } => wakeup_remedy(source),
            OpenError::Node { source: NodeCreationFailure::InsufficientPermissions, .. } => Remedy::OtherUser,
            _ => Remedy::None,
        }
    }

    fn parts(&self) -> (&str, &str, &str, &dyn std::error::Error) {
        match self {
            OpenError::ServiceName { prefix, service, source } => (prefix, "service", service, source),
            OpenError::NodeName { prefix, node, source } => (prefix, "node", node, source),
            OpenError::Node { prefix, node, source } => (prefix, "node", node, source),
            OpenError::Topic { prefix, service, source } => (prefix, "service", service, source),
            OpenError::Wakeup { prefix, service, source } => (prefix, "service", service, source),
        }
    }
}

impl core::fmt::Display for OpenError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let (prefix, what, name, source) = self.parts();
        write!(f, "cannot open {what} '{name}' ({source}): ")?;
        match self.remedy() {
            Remedy::OtherUser => write!(
                f,
                "the cell's shared memory on prefix '{prefix}' belongs to another user and is owner-only: \
                 run the supervisor as that user, or choose another `cell.prefix`"
            ),
            Remedy::OtherCell => write!(
                f,
                "another cell with incompatible settings (a different build of the message contract) \
                 uses prefix '{prefix}': run `supervisor down` there or choose another `cell.prefix`"
            ),
            Remedy::StaleResources => write!(
                f,
                "stale resources of a crashed cell remain on prefix '{prefix}': run `supervisor down` \
                 on that prefix"
            ),
            Remedy::None => write!(
                f,
                "another cell may use prefix '{prefix}', or stale resources remain: run `supervisor down` \
                 on that prefix or choose another `cell.prefix`"
            ),
        }
    }
}

impl std::error::Error for OpenError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(match self {
            OpenError::ServiceName { source, .. } => source,
            OpenError::NodeName { source, .. } => source,
            OpenError::Node { source, .. } => source,
            OpenError::Topic { source, .. } => source,
            OpenError::Wakeup { source, .. } => source,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn topic(source: PublishSubscribeOpenOrCreateError) -> OpenError {
        OpenError::Topic { prefix: "lab".into(), service: "lab/sensor".into(), source }
    }

    #[test]
    fn an_incompatible_service_names_the_prefix_and_the_ways_out() {
        let e = topic(OpenErr::IncompatibleTypes.into());
        let text = e.to_string();
        assert!(text.starts_with("cannot open service 'lab/sensor'"), "{text}");
        assert!(text.contains("incompatible settings") && text.contains("prefix 'lab'"), "{text}");
        assert!(text.contains("`supervisor down`") && text.contains("`cell.prefix`"), "{text}");
        assert!(std::error::Error::source(&e).is_some());
    }

    #[test]
    fn each_cause_gets_its_own_advice() {
        let user = topic(CreateError::InsufficientPermissions.into()).to_string();
        assert!(user.contains("another user") && user.contains("owner-only"), "{user}");
        let stale = topic(OpenErr::ServiceInCorruptedState.into()).to_string();
        assert!(stale.contains("stale resources of a crashed cell"), "{stale}");
        let wakeup = OpenError::Wakeup {
            prefix: "lab".into(),
            service: "lab/sensor-wakeup".into(),
            source: EventOpen::IncompatibleMessagingPattern.into(),
        };
        assert!(wakeup.to_string().contains("incompatible settings"), "{wakeup}");
    }
}
