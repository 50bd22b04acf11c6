<?xml version="1.0" encoding="UTF-8" ?>
<!-- The test process holds many DDS participants (a context per test); Fast DDS 2.14's intraprocess delivery
     between them deadlocked a writer's deletion (EDPSimple::removeLocalWriter delivering to a reader whose PDP
     mutex the same thread held), so the tests' participants talk through their transports instead. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <library_settings>
    <intraprocess_delivery>OFF</intraprocess_delivery>
  </library_settings>
</dds>
